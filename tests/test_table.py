"""Table I reproduction: the transcription, the fit, the claim checks, and (slow) the whole table."""

import argparse

import pytest

from jaxpne.table import METHODS, Row, check_claims, linear_fit, main, paper_rows


def test_paper_transcription():
    paper = paper_rows()
    assert len(paper) == 36
    assert paper[(8, "pne_b5")].D == 6413 and paper[(8, "pne_b5")].L == 145
    assert paper[(9, "pne_b5")].D is None and paper[(1, "uct_ar")].D == 231
    assert all(p.N == 6 * p.b for p in paper.values())


def test_linear_fit_exact_line():
    slope, intercept, r2 = linear_fit([6, 12, 18], [10, 22, 34])
    assert (slope, intercept, r2) == pytest.approx((2.0, -2.0, 1.0))


def _rows(d5, d2):
    rows = []
    for b, (x5, x2) in enumerate(zip(d5, d2), start=1):
        for key, *_ in METHODS:
            d = {"pne_b5": x5, "pne_b5_prune": x5, "pne_b2": x2}.get(key)
            rows.append(Row(b, 6 * b, key, d, 4 * b if d else None, 2 * b, 5 * b, 0.1, 1.0, d or 30000))
    return rows


def test_claims_on_hand_made_rows():
    rows = _rows(d5=[100, 200, 300], d2=[500, None, 900])
    fits = {"jaxpne": linear_fit([6, 12, 18], [100, 200, 300]), "paper": (0, 0, 0.8)}
    claims = {c[:3]: (verdict, ev) for c, verdict, ev in check_claims(rows, paper_rows(), fits)}
    assert claims["(a)"][0] == "holds"  # no UCT row solved
    assert claims["(b)"][0] == "does not hold"
    assert claims["(c)"][0] == "holds"  # exact line, every b solved
    assert claims["(d)"][0] == "holds" and "30000+" in claims["(d)"][1]  # β=2 hit the limit at b=2
    # I / A = 2b / 5b = 0.40 lies inside the paper's range of ratios (0.34-0.44)
    assert claims["(f)"][0] == "holds"


def test_small_table_writes_outputs(tmp_path):
    args = argparse.Namespace(out=str(tmp_path), bearings=[1, 2], engine="jax")
    assert main(args) == 0
    for name in ("table1.md", "table1.csv", "table_D_vs_N.png", "table_TL_vs_N.png", "results.md"):
        assert (tmp_path / name).stat().st_size > 0
    text = (tmp_path / "results.md").read_text()
    assert "<!-- BEGIN table1 -->" in text and "<!-- BEGIN claims -->" in text


@pytest.mark.slow
def test_whole_table_pne_beta5_solves_every_b(tmp_path):
    args = argparse.Namespace(out=str(tmp_path), bearings=list(range(1, 10)), engine="jax")
    assert main(args) == 0
    import csv

    rows = list(csv.DictReader((tmp_path / "table1.csv").open()))
    beta5 = [r for r in rows if r["method"] == "pne_b5"]
    assert len(beta5) == 9 and all(r["D"] for r in beta5), beta5
    assert all(int(r["L"]) <= 5 * int(r["N"]) for r in beta5)
