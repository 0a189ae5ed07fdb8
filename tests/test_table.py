"""Table I reproduction: the transcription, the fit, the claim checks, and (slow) the whole table."""

import argparse
import csv

import pytest

from jaxpne.apps.eval import table1 as table
from jaxpne.problems.bearing import bearing_task
from jaxpne.planning.kinematic_reduction import bearing_reduction
from jaxpne.search import SearchConfig, run_search
from jaxpne.apps.eval.table1 import METHODS, Row, check_claims, main, paper_rows
from jaxpne.core.stats import linear_fit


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


def test_small_table_writes_what_it_measured(tmp_path):
    args = argparse.Namespace(out=str(tmp_path), bearings=[1, 2], engine="jax")
    assert main(args) == 0
    rows = list(csv.DictReader((tmp_path / "table1.csv").open()))
    assert [(r["b"], r["method"]) for r in rows] == [(str(b), key) for b in (1, 2) for key, *_ in METHODS]
    by = {(int(r["b"]), r["method"]): r for r in rows}
    # the numbers in the file are those of the search itself, rerun here with the other engine
    task = bearing_task(1)
    reduction, _ = bearing_reduction(task, 1)
    ref = run_search(task, SearchConfig(beta=5, max_nodes=30_000), reduction, engine="reference")
    row = by[(1, "pne_b5")]
    assert ref.solved and (int(row["D"]), int(row["L"]), int(row["I"]), int(row["A"])) == (ref.D, ref.L, ref.I, ref.A)
    for b in (1, 2):
        assert all(int(by[(b, k)]["N"]) == 6 * b for k, *_ in METHODS)
        assert by[(b, "uct")]["T_A"] == "" and by[(b, "uct")]["A"] == ""  # no AR, no T_A
        t_a = {by[(b, k)]["T_A"] for k in ("uct_ar", "pne_b2", "pne_b5", "pne_b5_prune")}
        assert len(t_a) == 1 and float(t_a.pop()) > 0  # one reduction per b, shared by the AR methods
    # the markdown: one line per b, our cell next to the paper's (b = 1: UCT+AR D = 231, L = 18)
    text = (tmp_path / "table1.md").read_text()
    line1 = next(ln for ln in text.splitlines() if ln.startswith("| 1 | 6 |"))
    assert "[231]" in line1 and "[18]" in line1 and f"{ref.D} [127]" in line1
    assert "IK solver build, once per process, not in any T_A" in text
    results = (tmp_path / "results.md").read_text()
    section = results.split("<!-- BEGIN table1 -->\n", 1)[1].split("<!-- END table1 -->", 1)[0]
    assert section.strip() == text.strip() and "<!-- BEGIN claims -->" in results
    for name in ("table_D_vs_N.png", "table_TL_vs_N.png"):  # real images of the size plot() asks for
        from matplotlib.image import imread

        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert imread(tmp_path / name).shape[:2] == (440, 660)  # 6 x 4 in at 110 dpi


def test_t_a_is_the_batched_solve_without_the_solver_build(monkeypatch):
    # One definition (docs/kinematics.md): T_A is the batched IK solve; building the solver (once per
    # process) is not in it. A slow build must not show in T_A, a slow solve must.
    import time

    from kinematics.ik import batched_ik as ik

    real_init, real_solve = ik.BatchedIK.__init__, ik.BatchedIK.solve

    def slow_init(self, *a, **k):
        time.sleep(1.5)
        real_init(self, *a, **k)

    solves = []  # wall time of each (slowed) solve, measured here: the load of the machine cancels out

    def slow_solve(self, *a, **k):
        start = time.perf_counter()
        time.sleep(0.4)
        out = real_solve(self, *a, **k)
        solves.append(time.perf_counter() - start)
        return out

    monkeypatch.setattr(ik, "_solvers", {})
    monkeypatch.setattr(ik.BatchedIK, "__init__", slow_init)
    monkeypatch.setattr(ik.BatchedIK, "solve", slow_solve)
    monkeypatch.setattr(table, "METHODS", (("pne_b5", "UCT+AR+PNE β=5", 5, True, False),))
    assert table.solver_build_time() >= 1.5
    assert table.solver_build_time() < 0.1  # built once per process
    monkeypatch.setattr(ik, "_solvers", {})  # run_rows must build it itself, before any T_A starts
    (row,) = table.run_rows([1], progress=False)
    (solve_s,) = solves
    # T_A = the solve plus the choice of candidates (milliseconds); a build inside it would add 1.5 s
    assert solve_s <= row.T_A < solve_s + 0.75, (row.T_A, solve_s)


@pytest.mark.slow
def test_whole_table_pne_beta5_solves_every_b(tmp_path):
    args = argparse.Namespace(out=str(tmp_path), bearings=list(range(1, 10)), engine="jax")
    assert main(args) == 0
    rows = list(csv.DictReader((tmp_path / "table1.csv").open()))
    beta5 = [r for r in rows if r["method"] == "pne_b5"]
    assert len(beta5) == 9 and all(r["D"] for r in beta5), beta5
    assert all(int(r["L"]) <= 5 * int(r["N"]) for r in beta5)
