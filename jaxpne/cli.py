"""The ``jaxpne`` command line. Each sub-command is a thin layer over a library function.

Exit codes (see :mod:`jaxpne.errors`): 0 ok, 2 bad input, 3 no plan found, 4 invalid plan.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from jaxpne import stochastic_cli
from jaxpne.errors import EXIT_INVALID_PLAN, EXIT_NO_PLAN, EXIT_OK, JaxpneError


def _task_from_args(args):
    """The task named on the command line: ``DOMAIN PROBLEM`` or ``--bearings B``."""
    from jaxpne.bearing import bearing_task
    from jaxpne.grounding import load_task

    if getattr(args, "bearings", None) is not None:
        return bearing_task(args.bearings)
    if not (args.domain and args.problem):
        raise SystemExit("error: give DOMAIN PROBLEM, or --bearings B for the built-in bearing task")
    task = load_task(args.domain, args.problem)
    for note in task.notes:
        print(f"jaxpne: note: {note}", file=sys.stderr)
    return task


def cmd_bearings(args) -> int:
    from jaxpne.bearing import write_bearing_task

    domain, problem = write_bearing_task(args.num_bearings, args.out)
    print(f"wrote {domain}\nwrote {problem}")
    return EXIT_OK


def cmd_ground(args) -> int:
    from jaxpne.stats import task_summary

    summary = task_summary(_task_from_args(args), args.branching_states)
    if args.json:
        print(json.dumps(summary, indent=2))
        return EXIT_OK
    print(f"task {summary['task']}: {summary['atoms']} atoms ({summary['words']} words of 32 bits), "
          f"{summary['ground_actions']} ground actions of {summary['action_schemas']} schemas, "
          f"{summary['goal_atoms']} goal atoms")
    print(f"applicable in the initial state: {summary['applicable_initially']}; largest branching seen: "
          f"{summary['largest_branching']} (over the first {summary['states_explored_for_branching']} "
          "states of a breadth-first exploration)")
    if summary["goal_true_initially"]:
        print("note: the goal already holds in the initial state (the plan is empty)")
    return EXIT_OK


def cmd_validate(args) -> int:
    from jaxpne.grounding import load_task
    from jaxpne.plans import read_plan
    from jaxpne.validate import validate_plan

    task = load_task(args.domain, args.problem)
    result = validate_plan(task, read_plan(task, args.plan))
    print(("valid: " if result.ok else "INVALID: ") + result.message)
    return EXIT_OK if result.ok else EXIT_INVALID_PLAN


def _search_config(args):
    from jaxpne.search import SearchConfig

    # --mode picks the preset; the options given on the command line override it
    options = dict(c=args.c, kappa=args.kappa, seed=args.seed,
                   prune_repeated_states=args.prune_repeated, sigma_per_schema=args.sigma_per_schema,
                   anytime=args.anytime)
    paper_defaults = dict(beta=5, max_nodes=30_000) if args.mode == "paper" else {}
    for name in ("beta", "max_nodes"):
        value = getattr(args, name)
        if value is not None:
            options[name] = value
        elif name in paper_defaults:
            options[name] = paper_defaults[name]
    return SearchConfig.for_mode(args.mode, **options)


def cmd_plan(args) -> int:
    from jaxpne.planner import plan_task
    from jaxpne.search.compile_cache import enable_compilation_cache

    enable_compilation_cache()  # opt in: later runs load the compiled search instead of compiling

    task = _task_from_args(args)
    config = _search_config(args).replace(failure=stochastic_cli.failure_model_from_args(args, task))
    outcome = plan_task(task, config, engine=args.engine,
                        bearings=args.bearings, use_ar=not args.no_ar, scene=args.scene)
    if args.plan_out and outcome.result.solved:
        from jaxpne.plans import format_ipc

        Path(args.plan_out).write_text(format_ipc(task, list(outcome.result.plan)))
    if args.json:
        print(json.dumps(outcome.to_dict(), indent=2))
    else:
        print(outcome.human_report())
    return EXIT_OK if outcome.result.solved else EXIT_NO_PLAN


def cmd_ik(args) -> int:
    from kinematics.report import print_feasibility

    return print_feasibility(num_bearings=args.bearings, scene_file=args.scene, use_cache=not args.no_cache)


def cmd_table(args) -> int:
    from jaxpne.search.compile_cache import enable_compilation_cache
    from jaxpne.table import main as table_main

    enable_compilation_cache()

    return table_main(args)


def cmd_replay(args) -> int:
    from jaxpne.playback.cli import replay_main

    return replay_main(args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="jaxpne", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("bearings", help="write the bearing-inspection domain and problem for B bearings")
    p.add_argument("num_bearings", type=int, metavar="B")
    p.add_argument("--out", default=".", help="output folder (default: current folder)")
    p.set_defaults(func=cmd_bearings)

    def task_args(p):
        p.add_argument("domain", nargs="?", help="PDDL domain file")
        p.add_argument("problem", nargs="?", help="PDDL problem file")
        p.add_argument("--bearings", type=int, metavar="B", help="the built-in bearing task with B bearings")

    p = sub.add_parser("ground", help="ground a task and print its size")
    task_args(p)
    p.add_argument("--json", action="store_true")
    p.add_argument("--branching-states", type=int, default=2000,
                   help="states explored breadth-first to find the largest branching (default 2000)")
    p.set_defaults(func=cmd_ground)

    p = sub.add_parser("validate", help="replay a plan (IPC or JSON) and report the first failure")
    p.add_argument("domain")
    p.add_argument("problem")
    p.add_argument("plan")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("plan", help="plan with MCTS + PNE (bearing task: action reduction by IK on)")
    task_args(p)
    p.add_argument("--beta", type=int, default=None,
                   help="bridging factor; 0 = plain UCT (default 5; --mode robust: 0)")
    p.add_argument("--c", type=float, default=math.sqrt(2), help="UCT exploration constant (default sqrt 2)")
    p.add_argument("--kappa", type=float, default=3.0, help="exponent of the repetition term sigma (default 3)")
    p.add_argument("--mode", choices=("paper", "robust"), default="paper",
                   help="paper: the paper's PNE (default); robust: width-based PNE for general STRIPS tasks "
                        "(novelty 2, 10^6 nodes, plan shortening; docs/search.md)")
    p.add_argument("--max-nodes", type=int, default=None,
                   help="node limit (default 30000; --mode robust: 1000000)")
    p.add_argument("--seed", type=int, default=None, help="random tie-break seed (default: lowest index)")
    p.add_argument("--engine", choices=("auto", "jax", "reference"), default="auto",
                   help="search engine; both build the same tree. auto (default): the reference engine "
                        "for small trees (no JAX import, no compile), JAX past half a second")
    p.add_argument("--prune-repeated", action="store_true",
                   help="beyond the paper: skip children whose state repeats an ancestor's (docs/performance.md)")
    p.add_argument("--sigma-per-schema", action="store_true",
                   help="beyond the paper: count repetitions per action schema for sigma")
    p.add_argument("--anytime", action="store_true",
                   help="beyond the paper: search on to the node limit and return the shortest plan")
    p.add_argument("--no-ar", action="store_true",
                   help="no action reduction (the paper's UCT column); the plan is then checked against IK")
    p.add_argument("--scene", default=None,
                   help="scene file for action reduction (default: the shipped bearing cell); AR applies "
                        "whenever the scene describes every action schema of the task")
    p.add_argument("--plan-out", default=None, help="write the plan here in IPC format")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    stochastic_cli.add_failure_args(p)
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("ik", help="batched IK feasibility of all global actions of the bearing cell")
    p.add_argument("--bearings", type=int, default=9, metavar="B")
    p.add_argument("--scene", default=None)
    p.add_argument("--no-cache", action="store_true", help="solve again even if cached")
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser("table", help="reproduce the paper's Table I")
    p.add_argument("--bearings", type=int, nargs="*", default=list(range(1, 10)))
    p.add_argument("--out", default="docs", help="folder for CSV, markdown and plots (default docs)")
    p.add_argument("--engine", choices=("auto", "jax", "reference"), default="jax")
    p.set_defaults(func=cmd_table)

    p = sub.add_parser("replay", help="play a plan back in Meshcat (HTML file or live viewer)")
    p.add_argument("plan", help="jaxpne plan --json output, or an IPC plan file (with --bearings)")
    p.add_argument("--bearings", type=int, default=None, metavar="B")
    p.add_argument("--html", default=None, help="write a self-contained HTML file")
    p.add_argument("--live", action="store_true", help="serve the live viewer until Ctrl-C")
    p.add_argument("--scene", default=None)
    p.add_argument("--fps", type=int, default=30)
    p.set_defaults(func=cmd_replay)

    stochastic_cli.add_parsers(sub, task_args, _task_from_args)  # execute, tree
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except JaxpneError as e:
        print(f"jaxpne: error: {e}", file=sys.stderr)
        return e.exit_code


if __name__ == "__main__":
    sys.exit(main())
