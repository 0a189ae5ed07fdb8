"""Summaries of a rows file: coverage, D, L and times per problem set and planner; D against N with a
linear fit per bearing reading; the plots. Used by ``scripts/compare_peers.py`` for docs/results.md."""

from __future__ import annotations

import contextlib
import statistics
from pathlib import Path


from jaxpne.core.inputs import OutputFiles
from jaxpne.core.stats import linear_fit
from jaxpne.apps.eval.doc_sections import markdown_table
from jaxpne.apps.sweep.planners import DEFAULT_MODE, PEERS


def _num(v):
    if v in ("", None):
        return None
    x = float(v)
    return int(x) if x.is_integer() else x


def _median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def _fmt(x, digits=2):
    if x is None:
        return None
    return f"{x:.{digits}f}" if isinstance(x, float) and not float(x).is_integer() else f"{x:g}"


def planner_order(rows: list[dict]) -> list[str]:
    """jaxpne modes first (the command line's default first), then the peers in their fixed order."""
    names = {r["planner"] for r in rows}
    modes = sorted(n for n in names if n not in PEERS)
    modes.sort(key=lambda n: n != DEFAULT_MODE)
    return modes + [p for p in PEERS if p in names]


def set_order(rows: list[dict]) -> list[str]:
    seen = []
    for r in rows:
        if r["set"] not in seen:
            seen.append(r["set"])
    return seen


def coverage_table(rows: list[dict]) -> tuple[list[str], list[list]]:
    """One line per (set, planner): solved / cells, median L, L / FD's L, median wall s, median search s,
    median D, median expansions per plan step, and the other outcomes counted."""
    header = ["set", "planner", "solved", "median L", "L / FD L", "median wall s", "median search s",
              "median D", "expansions / L", "timeouts", "node limit / no plan", "errors"]
    fd = {(r["set"], r["problem"]): _num(r["L"]) for r in rows
          if r["planner"] == "fd-lama-first" and r["status"] == "solved"}
    out = []
    for s in set_order(rows):
        for p in planner_order(rows):
            cell = [r for r in rows if r["set"] == s and r["planner"] == p]
            if not cell:
                continue
            solved = [r for r in cell if r["status"] == "solved"]
            ratios = [_num(r["L"]) / fd[(s, r["problem"])] for r in solved
                      if fd.get((s, r["problem"])) and _num(r["L"]) is not None]
            count = lambda *st: sum(r["status"] in st for r in cell)  # noqa: E731
            per_step = [_num(r["expansions"]) / _num(r["L"]) for r in solved  # rows before the column: none
                        if _num(r.get("expansions")) is not None and _num(r["L"])]
            out.append([s, p, f"{len(solved)}/{len(cell)}", _fmt(_median(_num(r["L"]) for r in solved), 1),
                        _fmt(_median(ratios)), _fmt(_median(_num(r["wall_s"]) for r in solved)),
                        _fmt(_median(_num(r["search_s"]) for r in solved), 3) if p not in PEERS else "n/a",
                        _fmt(_median(_num(r["D"]) for r in solved), 0) if p not in PEERS else "n/a",
                        (_fmt(_median(per_step)) or "not recorded") if p not in PEERS else "n/a",
                        count("timeout"), count("no_plan"), count("error", "invalid_plan")])
    return header, out


def reading_sets(rows: list[dict]) -> list[str]:
    return [s for s in set_order(rows) if any(r["set"] == s and r["b"] not in ("", None) for r in rows)]


def d_vs_n_table(rows: list[dict]) -> tuple[list[str], list[list]]:
    """Per bearing reading and jaxpne mode: the largest b solved, D at b = 1, 8, 16, 32 and the linear fit
    D = a N + c over the solved b (R^2). Peers report no node count here."""
    header = ["reading", "planner", "solved b", "D(b=1)", "D(b=8)", "D(b=16)", "D(b=32)", "fit D = a·N + c", "R²"]
    out = []
    for s in reading_sets(rows):
        for p in planner_order(rows):
            if p in PEERS:
                continue
            solved = sorted(((_num(r["b"]), _num(r["N"]), _num(r["D"])) for r in rows
                             if r["set"] == s and r["planner"] == p and r["status"] == "solved"),
                            key=lambda t: t[0])
            if not any(r["set"] == s and r["planner"] == p for r in rows):
                continue
            by_b = {b: d for b, _, d in solved}
            fit = linear_fit([n for _, n, _ in solved], [d for _, _, d in solved], min_points=3)
            bs = [b for b, _, _ in solved]
            cells = sum(r["set"] == s and r["planner"] == p for r in rows)
            span = f"{len(bs)} of {cells}" + (f" (max {max(bs)})" if bs else "")
            out.append([s, p, span, by_b.get(1), by_b.get(8), by_b.get(16), by_b.get(32),
                        f"{fit[0]:.1f}·N {fit[1]:+.0f}" if fit else None, f"{fit[2]:.3f}" if fit else None])
    return header, out


def plot_readings(rows: list[dict], out_dir: str | Path, files=None) -> list[Path]:
    """``compare_D_vs_N.png`` (jaxpne modes) and ``compare_wall_vs_N.png`` (every planner), one panel per reading."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sets = reading_sets(rows)
    paths = []
    for name, field, planners, ylabel in (
            ("compare_D_vs_N.png", "D", [p for p in planner_order(rows) if p not in PEERS], "D (expanded nodes)"),
            ("compare_wall_vs_N.png", "wall_s", planner_order(rows), "whole-process wall time [s]")):
        fig, axes = plt.subplots(1, max(1, len(sets)), figsize=(4 * max(1, len(sets)), 3.4), squeeze=False)
        for ax, s in zip(axes[0], sets):
            for p in planners:
                pts = sorted((_num(r["N"]), _num(r[field])) for r in rows if r["set"] == s and r["planner"] == p
                             and r["status"] == "solved" and _num(r[field]) is not None)
                if pts:
                    ax.plot(*zip(*pts), marker="o", ms=3, label=p)
            ax.set_title(s)
            ax.set_xlabel("N (sub-goals)")
            ax.set_yscale("log")
            ax.grid(alpha=0.3)
        axes[0][0].set_ylabel(ylabel)
        if axes[0][-1].get_legend_handles_labels()[0]:
            axes[0][-1].legend(fontsize=7)
        fig.tight_layout()
        path = Path(out_dir) / name
        with (contextlib.nullcontext(files) if files is not None else OutputFiles()) as staged:
            with staged.open(path, "--out", binary=True) as f:
                fig.savefig(f, format="png", dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def per_problem_table(rows: list[dict]) -> tuple[list[str], list[list]]:
    """One line per problem: N, then per planner ``L (wall s)`` or the status, and D for jaxpne modes."""
    planners = planner_order(rows)
    header = ["set", "problem", "N"]
    for p in planners:
        header += [f"{p} L (wall s)"] + (["D"] if p not in PEERS else [])
    by = {(r["set"], r["problem"], r["planner"]): r for r in rows}
    problems = []
    for r in rows:
        if (r["set"], r["problem"]) not in problems:
            problems.append((r["set"], r["problem"]))
    out = []
    for s, prob in problems:
        n = next((r["N"] for r in rows if r["set"] == s and r["problem"] == prob and r["N"]), "")
        line = [s, prob, n]
        for p in planners:
            r = by.get((s, prob, p))
            if r is None:
                cell = None
            elif r["status"] == "solved":
                cell = f"{r['L']} ({_fmt(_num(r['wall_s']), 1)})"
            else:
                cell = r["status"].replace("_", " ")
            line.append(cell)
            if p not in PEERS:
                line.append(r["D"] if r is not None and r["status"] == "solved" else None)
        out.append(line)
    return header, out


def report_text(rows: list[dict]) -> str:
    """The markdown of the comparison: coverage, D against N, and every problem."""
    h1, t1 = coverage_table(rows)
    h2, t2 = d_vs_n_table(rows)
    h3, t3 = per_problem_table(rows)
    return ("### Coverage, plan length and time per problem set\n\n" + markdown_table(h1, t1)
            + "\n### D against N per bearing reading (jaxpne modes)\n\n" + markdown_table(h2, t2)
            + "\n### Every problem: L (whole-process wall s), or what happened\n\n" + markdown_table(h3, t3))
