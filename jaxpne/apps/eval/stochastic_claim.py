"""The paper's claim on stochastic outcomes (Sec. III-D), measured: ``scripts/stochastic_table.py``.

Claim: with a shutter that fails with probability ``f``, the probabilistic bridging factor
``beta_P = 2 + u`` is correct to probability ``P = 1 - f^u`` that a face is inspected.

Measurement (``docs/results.md``, section "stochastic", states it in words): one search per seed with
``beta = beta_P`` and the failure model, all seeds of one (f, u) in one batch (``run_search_batch``).
Along the returned plan, the states are those of the tree's nodes (a step that failed in the tree
keeps its state). A *bridge* is the stretch of the plan from one sub-goal node (a node whose action
made a goal atom true; the root counts as the first) to the next; a face is *inspected within a
bridging subtree of depth beta_P* iff the bridge that ends at the node first presenting it has at most
``beta_P`` actions, i.e. it was found before the bridging counter reached ``beta_P`` (a longer bridge
means the search demoted the subtree and found the face only later, at a lower level). A search
counts as a success for the claim iff it is solved and every face of every bearing was inspected so.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from jaxpne.search import SearchConfig, outcomes, run_search_batch

FACE_PREFIX = "(presented "


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion ``k / n``."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _goal_atoms(task) -> list[int]:
    return [i for i in range(len(task.atoms)) if task.goal[i // 32] >> (i % 32) & 1]


def _has(bitset, i) -> bool:
    return bool(bitset[i // 32] >> (i % 32) & 1)


def face_bridges(task, result, reduction=None) -> dict[int, tuple[int, int, int]]:
    """{face atom: (bridge length, present attempts, failed attempts)} along a solved plan.

    The bridge ends at the plan node that first presents the face (see the module docstring).
    *Attempts* are the children of that node's parent whose action presents the face (every
    applicable kept action is a child): the tree's independent tries at that depth; *failed* counts
    the steps of the same bridge that presented the face and failed in the tree (the paper's
    repeated present action, "retries" on the plan).
    """
    from jaxpne.planning.execute import predicted_states

    states = predicted_states(task, task.init, result)
    faces = {i for i in _goal_atoms(task) if task.atoms[i].startswith(FACE_PREFIX)}
    kept = np.ones(task.num_actions, bool) if reduction is None else reduction.feasible_actions
    failed_steps = set(outcomes.failed_steps(task, result.config, result.plan_nodes, list(result.plan)))
    last_subgoal, out = 0, {}
    for k in range(len(result.plan)):
        new = task.goal & states[k + 1] & ~states[k]
        if not new.any():
            continue
        for i in faces:
            if _has(new, i) and i not in out:
                tries = np.flatnonzero(task.applicable_mask(states[k]) & kept
                                       & np.array([_has(row, i) for row in task.add]))
                retries = sum(1 for j in range(last_subgoal, k) if j in failed_steps
                              and _has(task.add[result.plan[j]], i))
                out[i] = (k + 1 - last_subgoal, len(tries), retries)
        last_subgoal = k + 1
    return out


def claim_row(task, reduction, f: float, u: int, seeds: int, max_nodes: int) -> dict:
    """One (f, u) cell of the claim table: ``seeds`` searches in one batch."""
    beta = 2 + u
    model = outcomes.shutter_failure(task, f)
    base = SearchConfig(beta=beta, max_nodes=max_nodes, failure=model)
    start = time.perf_counter()
    results = run_search_batch(task, list(range(seeds)), reduction, base=base)
    wall = time.perf_counter() - start
    num_faces = sum(task.atoms[i].startswith(FACE_PREFIX) for i in _goal_atoms(task))
    searches_ok = faces_ok = faces_total = solved = 0
    lengths, tries, failed_tries = [], [], []
    for r in results:
        if not r.solved:
            faces_total += num_faces
            continue
        solved += 1
        bridges = face_bridges(task, r, reduction)
        ok = [length <= beta for length, _, _ in bridges.values()]
        lengths += [length for length, _, _ in bridges.values()]
        tries += [t for _, t, _ in bridges.values()]
        failed_tries += [x for _, _, x in bridges.values()]
        faces_ok += sum(ok)
        faces_total += num_faces
        searches_ok += all(ok) and len(ok) == num_faces
    p_face = 1 - f ** u
    return dict(f=f, u=u, beta=beta, seeds=seeds, solved=solved, searches_ok=searches_ok,
                faces_ok=faces_ok, faces_total=faces_total, p_face=p_face, p_search=p_face ** num_faces,
                num_faces=num_faces, longest_bridge=max(lengths, default=0),
                mean_bridge=float(np.mean(lengths)) if lengths else 0.0,
                mean_tries=float(np.mean(tries)) if tries else 0.0,
                faces_retried=int(np.sum(np.array(failed_tries) > 0)),
                most_retries=int(max(failed_tries, default=0)), wall_s=wall)


def curve_rows(bearings, fs, u: int, seeds: int, max_nodes: int, reduction_for) -> list[dict]:
    """D, L and solved rate against f for each b (``seeds`` searches per cell, one batch per b)."""
    from jaxpne.problems.bearing import bearing_task

    rows = []
    for b in bearings:
        task = bearing_task(b)
        reduction = reduction_for(task, b)
        configs = [SearchConfig(beta=2 + u, max_nodes=max_nodes, seed=s, failure=outcomes.shutter_failure(task, f))
                   for f in fs for s in range(seeds)]
        results = run_search_batch(task, configs, reduction)
        for j, f in enumerate(fs):
            cell = results[j * seeds:(j + 1) * seeds]
            ok = [r for r in cell if r.solved]
            rows.append(dict(b=b, f=f, solved=len(ok), seeds=seeds,
                             D=float(np.median([r.D for r in ok])) if ok else None,
                             L=float(np.median([r.L for r in ok])) if ok else None))
    return rows


def execution_rows(bearings, f: float, runs: dict, reduction_for, max_nodes: int) -> list[dict]:
    """Closed-loop success at failure ``f`` per b and policy (``runs``: policy -> runs)."""
    from jaxpne.problems.bearing import bearing_task
    from jaxpne.planning.execute import execute_runs, summarize

    rows = []
    for b in bearings:
        task = bearing_task(b)
        reduction = reduction_for(task, b)
        model = outcomes.shutter_failure(task, f)
        for policy, k in runs.items():
            start = time.perf_counter()
            records = execute_runs(task, reduction, SearchConfig.for_mode("paper", max_nodes=max_nodes, seed=0, failure=model),
                                   model, policy, k, world_seed=1)
            rows.append(dict(b=b, policy=policy, wall_s=time.perf_counter() - start, **summarize(records)))
    return rows


def _fmt_ci(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"{k / n:.3f} [{lo:.3f}, {hi:.3f}]" if n else "-"


def render(claim: list[dict], curves: list[dict], execution: list[dict], command: str, wall_s: float) -> str:
    from jaxpne.apps.eval.doc_sections import markdown_table

    text = [f"Generated by `{command}` ({wall_s:.0f} s on this machine). Bearing task b = 1 with action "
            "reduction, shutter failure f on every present-* action, β = β_P = 2 + u, one batch of "
            f"{claim[0]['seeds']} seeds per cell; 95 % Wilson intervals in brackets.\n"]
    rows = [[r["f"], r["u"], r["beta"], f"{r['p_face']:.3f}", _fmt_ci(r["faces_ok"], r["faces_total"]),
             f"{r['p_search']:.3f}", _fmt_ci(r["searches_ok"], r["seeds"]), f"{r['solved']}/{r['seeds']}",
             f"{r['mean_bridge']:.2f}", r["longest_bridge"], r["faces_retried"], f"{r['mean_tries']:.2f}"]
            for r in claim]
    text.append(markdown_table(["f", "u", "β_P", "P = 1 − f^u (face)", "measured face", "P^4 (bearing)",
                                "measured bearing (all 4 faces)", "solved", "mean face bridge",
                                "longest", "faces retried in-bridge", "present tries per node"], rows))
    fs = sorted({r["f"] for r in curves})
    text.append(f"\nD (median over solved seeds), L (median) and solved rate against f, β_P = "
                f"{2 + 3} (u = 3), {curves[0]['seeds']} seeds per cell:\n")
    by = {(r["b"], r["f"]): r for r in curves}
    header = ["b"] + [f"f={f} {x}" for f in fs for x in ("D", "L", "solved")]
    rows = [[b] + [v for f in fs for v in (by[b, f]["D"], by[b, f]["L"], f"{by[b, f]['solved']}/{by[b, f]['seeds']}")]
            for b in sorted({r["b"] for r in curves})]
    text.append(markdown_table(header, rows))
    if execution:
        text.append("\nClosed-loop execution at f = 0.3 (`jaxpne execute`; β = 5, at most 3·10^4 nodes per "
                    "search, planner simulates the failures, world seed 1):\n")
        rows = [[r["b"], r["policy"], f"{r['successes']}/{r['runs']}", f"{r['mean_extra_actions']:.2f}"
                 if r["mean_extra_actions"] is not None else "-", f"{r['mean_world_failures']:.2f}",
                 f"{r['mean_replans']:.2f}", f"{r['mean_resumed']:.2f}", r["max_nodes_per_search"],
                 f"{r['mean_time_s']:.3f}"] for r in execution]
        text.append(markdown_table(["b", "policy", "success", "extra actions", "world failures", "replans",
                                    "resumed on plan path", "largest search D", "s per run"], rows))
        reasons = sorted({(r["b"], r["policy"], why) for r in execution for why in r["failure_reasons"]})
        text += [f"- b = {b}, {policy}: failed runs: {why}" for b, policy, why in reasons]
    text.append("\n![measured against 1 - f^u](stochastic_claim.png)\n")
    return "\n".join(text)


def plot(claim: list[dict], curves: list[dict], out: Path, files) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for f, marker in zip(sorted({r["f"] for r in claim}), "osD"):
        rows = [r for r in claim if r["f"] == f]
        us = [r["u"] for r in rows]
        ax1.plot(us, [r["p_search"] for r in rows], ls="--", marker=marker, mfc="none",
                 label=f"f={f}: P^4 = (1 − f^u)^4")
        meas = [r["searches_ok"] / r["seeds"] for r in rows]
        ci = [wilson(r["searches_ok"], r["seeds"]) for r in rows]
        ax1.errorbar(us, meas, yerr=[[max(m - lo, 0) for m, (lo, _) in zip(meas, ci)],
                                        [max(hi - m, 0) for m, (_, hi) in zip(meas, ci)]],
                     marker=marker, ls="-", capsize=3, label=f"f={f}: measured")
    ax1.set_xlabel("u (β_P = 2 + u)")
    ax1.set_ylabel("searches with all 4 faces inside β_P")
    ax1.set_xticks([1, 2, 3])
    ax1.legend(fontsize=7)
    for f in sorted({r["f"] for r in curves}):
        rows = sorted((r for r in curves if r["f"] == f and r["D"] is not None), key=lambda r: r["b"])
        ax2.plot([r["b"] for r in rows], [r["D"] for r in rows], marker="o", label=f"f={f}")
    ax2.set_xlabel("b (bearings)")
    ax2.set_ylabel("median D (β_P = 5)")
    ax2.set_yscale("log")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    with files.open(out, "--out", binary=True) as f:
        fig.savefig(f, format="png", dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    import argparse

    from jaxpne.problems.bearing import bearing_task
    from jaxpne.planning.kinematic_reduction import bearing_reduction
    from jaxpne.core.inputs import OutputFiles
    from jaxpne.apps.eval.doc_sections import update_section

    parser = argparse.ArgumentParser(description="measure the paper's stochastic-bridging claim")
    parser.add_argument("--seeds", type=int, default=1000, help="searches per (f, u) cell (default 1000)")
    parser.add_argument("--curve-seeds", type=int, default=30, help="searches per (b, f) cell (default 30)")
    parser.add_argument("--bearings", type=int, nargs="*", default=list(range(1, 10)))
    parser.add_argument("--execute-bearings", type=int, nargs="*", default=None,
                        help="b of the closed-loop runs (default: --bearings)")
    parser.add_argument("--runs", type=int, default=100, help="closed-loop runs per b, reuse policy")
    parser.add_argument("--scratch-runs", type=int, default=20, help="closed-loop runs per b, scratch policy")
    parser.add_argument("--out", default="docs")
    args = parser.parse_args(argv)
    start = time.perf_counter()

    def reduction_for(task, b):
        return bearing_reduction(task, b)[0]

    task = bearing_task(1)
    claim = [claim_row(task, reduction_for(task, 1), f, u, args.seeds, 30_000)
             for f in (0.1, 0.3, 0.5) for u in (1, 2, 3)]
    curves = curve_rows(args.bearings, (0.0, 0.1, 0.3, 0.5), 3, args.curve_seeds, 30_000, reduction_for)
    runs = {p: k for p, k in (("reuse", args.runs), ("scratch", args.scratch_runs)) if k > 0}
    execute_bearings = args.bearings if args.execute_bearings is None else args.execute_bearings
    execution = execution_rows(execute_bearings, 0.3, runs, reduction_for, 30_000) if runs else []
    out = Path(args.out)
    command = "python scripts/stochastic_table.py" + (" " + " ".join(argv) if argv else "")
    with OutputFiles() as files:  # the picture and its section together, or neither
        plot(claim, curves, out / "stochastic_claim.png", files)
        update_section(out / "results.md", "stochastic", render(claim, curves, execution, command,
                                                                time.perf_counter() - start), files)
    for r in execution:
        print(f"b={r['b']} {r['policy']}: success {r['successes']}/{r['runs']}, largest search "
              f"{r['max_nodes_per_search']} nodes")
    print(f"wrote {out / 'results.md'} (section stochastic) and {out / 'stochastic_claim.png'}")
    return 0
