"""Regenerate the paper's Table I on the bearing task, next to the published numbers.

For every ``b``: UCT (β = 0, no AR), UCT+AR (β = 0), UCT+AR+PNE β = 2 and β = 5; node limit 3·10^4,
c = √2, κ = 3, uniform reward 1. ``T_A`` is the batched IK solve for all global actions of the
scene, measured cold (no cache) by the solve itself (``ActionReduction.solve_time_s``, as in
``docs/kinematics.md``); the one-time solver build (import, URDF parse, seeds) is built and timed
before the first ``b`` and reported apart, never inside ``T_A``. ``T_L`` is the warm search time.
Writes CSV, markdown and two plots.
``scripts/reproduce_table.py`` and ``jaxpne table`` both call :func:`main`.
"""

from __future__ import annotations

import csv
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from jaxpne.core.errors import EXIT_OK, PlanningInputError
from jaxpne.core.inputs import OutputFiles
from jaxpne.core.stats import linear_fit
from jaxpne.apps.eval.doc_sections import markdown_table, update_sections

METHODS = (  # (key, label, beta, action reduction, prune repeated states)
    ("uct", "UCT", 0, False, False),
    ("uct_ar", "UCT+AR", 0, True, False),
    ("pne_b2", "UCT+AR+PNE β=2", 2, True, False),
    ("pne_b5", "UCT+AR+PNE β=5", 5, True, False),
    # Beyond the paper: the option measured best in docs/performance.md (last column, no paper value).
    ("pne_b5_prune", "UCT+AR+PNE β=5 + prune", 5, True, True),
)
NODE_LIMIT = 30_000


@dataclass
class Row:
    b: int
    N: int
    method: str
    D: int | None  # None: not solved within the node limit
    L: int | None
    I: int | None  # noqa: E741
    A: int | None
    T_L: float | None
    T_A: float | None
    nodes: int | None = None  # tree size when the search stopped (= D when solved)
    max_subgoals: int | None = None


def paper_rows() -> dict[tuple[int, str], Row]:
    """The paper's Table I, from ``jaxpne/data/paper_table1.csv``."""
    text = (resources.files("jaxpne.apps.eval") / "data" / "paper_table1.csv").read_text()
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    out = {}

    def num(v, kind):
        return kind(v) if v != "" else None

    for rec in csv.DictReader(lines):
        row = Row(int(rec["b"]), int(rec["N"]), rec["method"], num(rec["D"], int), num(rec["L"], int),
                  num(rec["I"], int), num(rec["A"], int), num(rec["T_L"], float), num(rec["T_A"], float))
        out[(row.b, row.method)] = row
    return out


def solver_build_time() -> float:
    """Seconds to build the batched IK solver with the default settings (0 once built in this
    process). Run before the rows so that no ``T_A`` pays for it."""
    from kinematics.ik.batched_ik import SolverSettings, get_solver

    start = time.perf_counter()
    get_solver(SolverSettings())
    return time.perf_counter() - start


def run_rows(bearings, engine: str = "jax", progress: bool = True) -> list[Row]:
    """Run the methods for every ``b``; returns one :class:`Row` per (b, method)."""
    from jaxpne.problems.bearing import TABLE_I_READING, bearing_task, reading_capacity_one
    from jaxpne.planning.kinematic_reduction import bearing_reduction
    from jaxpne.search import SearchConfig, run_search

    solver_build_time()

    jobs = [(b, m) for b in bearings for m in METHODS]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc="Table I", unit="run")
    rows = []
    for b in bearings:
        task = bearing_task(b, hi_capacity_one=reading_capacity_one(TABLE_I_READING))  # the paper's reading
        reduction, _ = bearing_reduction(task, b, use_cache=False)
        t_a = reduction.solve_time_s  # T_A: the batched IK solve alone (docs/kinematics.md)
        for key, _, beta, use_ar, prune in METHODS:
            if bar:
                bar.set_postfix_str(f"b={b} {key}")
            config = SearchConfig(beta=beta, max_nodes=NODE_LIMIT, prune_repeated_states=prune)
            r = run_search(task, config, reduction=reduction if use_ar else None, engine=engine)
            rows.append(Row(b, task.num_subgoals, key, r.D if r.solved else None, r.L if r.solved else None,
                            r.I if use_ar else None, r.A if use_ar else None, r.T_L,
                            t_a if use_ar else None, r.D, r.max_subgoals))
            if bar:
                bar.update(1)
    if bar:
        bar.close()
    return rows


def _fmt(v, digits=None):
    if v is None:
        return "-"
    return f"{v:.{digits}f}" if digits is not None else str(v)


def _cell(ours: Row, paper: Row | None, field: str, digits=None) -> str:
    mine = _fmt(getattr(ours, field), digits)
    theirs = _fmt(getattr(paper, field), digits) if paper else "-"
    return f"{mine} [{theirs}]"


def _pair(ours: Row, paper: Row | None, f1: str, f2: str, digits=None) -> str:
    a = f"{_fmt(getattr(ours, f1), digits)} / {_fmt(getattr(ours, f2), digits)}"
    b = f"{_fmt(getattr(paper, f1), digits)} / {_fmt(getattr(paper, f2), digits)}" if paper else "-"
    return f"{a} [{b}]"


TABLE1_HEADER = ["b", "N", "UCT D / L", "UCT+AR D", "L", "I / A", "T_L / T_A", "β=2 D", "L", "I / A", "T_L / T_A",
                 "β=5 D", "L", "I / A", "T_L / T_A", "β=5 + prune D", "L"]


def table1_markdown(rows: list[Row], paper: dict) -> str:
    """Table I in the paper's layout; every cell ``ours [paper]``."""
    by = {(r.b, r.method): r for r in rows}
    body = []
    for b in sorted({r.b for r in rows}):
        uct = by[(b, "uct")]
        cells = [str(b), str(uct.N), _pair(uct, paper.get((b, "uct")), "D", "L")]
        for key in ("uct_ar", "pne_b2", "pne_b5"):
            r, p = by[(b, key)], paper.get((b, key))
            cells += [_cell(r, p, "D"), _cell(r, p, "L"), _pair(r, p, "I", "A"), _pair(r, p, "T_L", "T_A", 2)]
        extra = by[(b, "pne_b5_prune")]
        cells += [_fmt(extra.D), _fmt(extra.L)]
        body.append(cells)
    return markdown_table(TABLE1_HEADER, body)


def write_csv(rows: list[Row], path: Path, files: OutputFiles) -> None:
    fields = list(Row.__dataclass_fields__)
    with files.open(path, "--out") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({k: getattr(r, k) for k in fields})


def plot(rows: list[Row], paper: dict, out: Path, files: OutputFiles) -> dict:
    """``table_D_vs_N.png`` (with a linear fit of β=5 and R²) and ``table_TL_vs_N.png``; returns fit info."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fits = {}
    fig, ax = plt.subplots(figsize=(6, 4))
    for key, label, *_ in METHODS[1:]:
        pts = [(r.N, r.D) for r in rows if r.method == key and r.D is not None]
        if pts:
            ax.plot(*zip(*pts), "o-", label=f"jaxpne {label}")
        if key in ("pne_b5", "pne_b5_prune") and len(pts) >= 2:
            slope, icpt, r2 = linear_fit(*zip(*pts))
            xs = [p[0] for p in pts]
            name = "β=5" if key == "pne_b5" else "β=5+prune"
            ax.plot(xs, [slope * x + icpt for x in xs], "--", lw=1,
                    label=f"fit {name}: D={slope:.0f}N{icpt:+.0f}, R²={r2:.3f}")
            fits["jaxpne" if key == "pne_b5" else "jaxpne + prune"] = (slope, icpt, r2)
        ppts = [(p.N, p.D) for (b, m), p in sorted(paper.items()) if m == key and p.D is not None]
        if ppts:
            ax.plot(*zip(*ppts), "x:", alpha=0.6, label=f"paper {label}")
        if key == "pne_b5" and len(ppts) >= 2:
            fits["paper"] = linear_fit(*zip(*ppts))
    ax.set_xlabel("N (sub-goals)")
    ax.set_ylabel("D (tree nodes at the first plan)")  # linear axis: the claim is about a line
    ax.legend(fontsize=7)
    ax.set_title("Tree size against the number of sub-goals")
    fig.tight_layout()
    with files.open(out / "table_D_vs_N.png", "--out", binary=True) as f:
        fig.savefig(f, format="png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4))
    for key, label, *_ in METHODS:
        pts = [(r.N, r.T_L) for r in rows if r.method == key and r.T_L is not None]
        ax.plot(*zip(*pts), "o-", label=f"jaxpne {label}")
        ppts = [(p.N, p.T_L) for (b, m), p in sorted(paper.items()) if m == key and p.T_L is not None]
        if ppts:
            ax.plot(*zip(*ppts), "x:", alpha=0.6, label=f"paper {label}")
    ax.set_xlabel("N (sub-goals)")
    ax.set_ylabel("T_L (s)")
    ax.set_yscale("log")
    ax.legend(fontsize=7)
    ax.set_title("Search time against the number of sub-goals (jaxpne: JAX on this CPU)")
    fig.tight_layout()
    with files.open(out / "table_TL_vs_N.png", "--out", binary=True) as f:
        fig.savefig(f, format="png", dpi=110)
    plt.close(fig)
    return fits


def check_claims(rows: list[Row], paper: dict, fits: dict) -> list[tuple[str, str, str]]:
    """The paper's claims on Table I, each as (claim, 'holds' / 'does not hold', the evidence)."""
    by = {(r.b, r.method): r for r in rows}
    bs = sorted({r.b for r in rows})

    def solved(method):
        return [b for b in bs if by[(b, method)].D is not None]

    out = []
    s = solved("uct")
    out.append(("(a) UCT alone finds no solution for any b", "holds" if not s else "does not hold",
                f"UCT solved b = {s or 'none'}"))
    s = solved("uct_ar")
    out.append(("(b) UCT+AR finds a solution only for b = 1", "holds" if s == [1] else "does not hold",
                f"UCT+AR solved b = {s or 'none'} (paper: b = 1, D = 231)"))
    s5 = solved("pne_b5")
    r2 = fits.get("jaxpne", (0, 0, float("nan")))[2]
    linear = s5 == bs and len(bs) >= 3 and r2 >= 0.9
    out.append(("(c) with β = 5, D grows about linearly in N", "holds" if linear else "does not hold",
                f"β = 5 solved b = {s5}; linear fit R² = {r2:.3f} (criterion: all b solved, R² ≥ 0.9; "
                f"paper's own R² = {fits.get('paper', (0, 0, float('nan')))[2]:.3f})"))
    sp = solved("pne_b5_prune")
    r2p = fits.get("jaxpne + prune", (0, 0, float("nan")))[2]
    linear = sp == bs and len(bs) >= 3 and r2p >= 0.9
    out.append(("(c') the same with the prune option (beyond the paper)", "holds" if linear else "does not hold",
                f"β = 5 + prune solved b = {sp}; linear fit R² = {r2p:.3f}"))
    pairs = []
    for b in bs:
        d2, d5 = by[(b, "pne_b2")].D, by[(b, "pne_b5")].D
        if d5 is not None:
            pairs.append((b, d2 if d2 is not None else by[(b, "pne_b2")].nodes, d5, d2 is None))
    more = [b for b, d2, d5, _ in pairs if d2 > d5]
    verdict = ("holds" if pairs and len(more) == len(pairs)
               else "partly holds" if 2 * len(more) >= len(pairs) > 0 else "does not hold")
    out.append(("(d) β = 2 expands more nodes than β = 5", verdict,
                f"D(β=2) > D(β=5) for b = {more} of the {len(pairs)} b that β = 5 solved "
                "('+': β = 2 hit the node limit); D(β=2) vs D(β=5): "
                + ", ".join(f"b={b}: {d2}{'+' if lim else ''} vs {d5}" for b, d2, d5, lim in pairs)))
    for beta, key in ((5, "pne_b5"), (2, "pne_b2")):
        checked = [(b, by[(b, key)].L, beta * by[(b, key)].N) for b in bs if by[(b, key)].L is not None]
        bad = [b for b, length, bound in checked if length > bound]
        out.append((f"(e) L ≤ N·β with β = {beta}" + (" (the correct factor)" if beta == 5 else ""),
                    "holds" if checked and not bad else "does not hold",
                    f"checked b = {[b for b, _, _ in checked]}; violated for b = {bad or 'none'}; "
                    f"largest L / (N·β) = {max((x / y for _, x, y in checked), default=float('nan')):.2f}"))
    ratios = [(b, by[(b, "pne_b5")].I, by[(b, "pne_b5")].A) for b in bs if by[(b, "pne_b5")].A]
    paper_ratios = [p.I / p.A for (b, m), p in paper.items() if m == "pne_b5" and p.A]
    lo, hi = min(paper_ratios), max(paper_ratios)
    inside = [b for b, i, a in ratios if lo - 0.1 <= i / a <= hi + 0.1]
    out.append(("(f) I / A in the paper's range", "holds" if len(inside) == len(ratios) else "does not hold",
                f"β = 5: I / A = {', '.join(f'{i}/{a}' for _, i, a in ratios)}; ratios "
                f"{min(i / a for _, i, a in ratios):.2f}–{max(i / a for _, i, a in ratios):.2f} against the "
                f"paper's {lo:.2f}–{hi:.2f} (criterion: within ±0.10 of the paper's range)"))
    return out


def main(args) -> int:
    out = Path(getattr(args, "out", "docs"))
    bearings = list(getattr(args, "bearings", range(1, 10)))
    if not bearings:
        raise PlanningInputError("give at least one B (e.g. --bearings 1 2 3), or leave --bearings out for "
                                 "b = 1..9", "--bearings")
    start = time.perf_counter()
    build_s = solver_build_time()
    rows = run_rows(bearings, engine=getattr(args, "engine", "jax"))
    wall = time.perf_counter() - start
    paper = paper_rows()
    table = table1_markdown(rows, paper)
    files = OutputFiles()  # the table's files all together, or none of them (a failure below leaves nothing)
    try:
        written = _write_outputs(rows, paper, table, out, files, build_s, wall)
        files.commit()
    except BaseException:
        files.discard()
        raise
    print(written["claims"])
    print(table)
    print("\n".join(written["fits"]))
    print(f"wrote {out / 'table1.md'}, {out / 'table1.csv'}, {out / 'table_D_vs_N.png'}, "
          f"{out / 'table_TL_vs_N.png'}, {out / 'results.md'}; whole table {wall:.1f} s")
    return EXIT_OK


def _write_outputs(rows: list[Row], paper: dict, table: str, out: Path, files: OutputFiles, build_s: float,
                   wall: float) -> dict:
    """Stage the CSV, the plots, ``table1.md`` and the two sections of ``results.md`` in ``files``."""
    write_csv(rows, out / "table1.csv", files)
    fits = plot(rows, paper, out, files)
    fit_lines = [f"- linear fit of D over N for β = 5 ({who}): D = {s:.1f}·N {i:+.1f}, R² = {r2:.3f}"
                 for who, (s, i, r2) in fits.items()]
    text = ("Generated by `jaxpne table` (or `python scripts/reproduce_table.py`) on the paper's reading of "
            "the bearing task (`--reading paper`: any number of bearings on the inspection table; "
            "docs/bearing-domain.md). Every cell: jaxpne "
            "[paper]. '-': no plan within 3·10^4 nodes. Times in seconds; T_L = the warm search; T_A = one "
            "batched IK solve of all global actions of the scene, cold (no cache), without the one-time "
            "solver build.\n\n" + table + "\n" + "\n".join(fit_lines)
            + f"\n\nIK solver build, once per process, not in any T_A: {build_s:.2f} s. "
            f"Whole table: {wall:.1f} s wall on this machine.\n\n"
            "![D against N](table_D_vs_N.png) ![T_L against N](table_TL_vs_N.png)\n")
    files.write_text(out / "table1.md", text, "--out")
    claims = check_claims(rows, paper, fits)
    claims_text = ("Checked by `jaxpne table` on the rows above:\n\n"
                   + "\n".join(f"- **{c}: {verdict}.** {evidence}." for c, verdict, evidence in claims) + "\n")
    update_sections(out / "results.md", {"table1": text, "claims": claims_text}, files)
    return {"claims": claims_text, "fits": fit_lines}

