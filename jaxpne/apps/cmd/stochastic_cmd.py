"""Command-line pieces of the stochastic outcomes: ``--shutter-failure`` / ``--failure-model`` options,
``jaxpne execute`` (closed-loop execution) and ``jaxpne tree`` (draw a search tree).

Values are checked by argparse ``type=`` functions (:mod:`jaxpne.apps.cmd.arg_types`, plus
:func:`probability` here; exit 2, ``argument --shutter-failure: ...``) before any work; output paths
are checked before the search; a bad model file exits 2 naming the file and key.
"""

from __future__ import annotations

import argparse
import json
import math

from jaxpne.apps.cmd import arg_types
from jaxpne.core.errors import EXIT_NO_PLAN, EXIT_OK, PlanningInputError
from jaxpne.core.inputs import check_output_file
from jaxpne.search.presets import ENGINES, MODES

MAX_RUNS = 100_000
MAX_TREE_NODES = 5000


def probability(text: str) -> float:
    """``type=`` for a failure probability: a finite number in ``[0, 1)``."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 1), got {text!r}") from None
    if math.isnan(value) or not 0.0 <= value < 1.0:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 1), got {text}")
    return value


def slip_probability(text: str) -> float:
    """``type=`` for ``--slip``: a finite number in ``[0, 1]`` (1: every transit with a bearing slips)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 1], got {text!r}") from None
    if math.isnan(value) or not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 1], got {text}")
    return value


def add_failure_args(p) -> None:
    p.add_argument("--shutter-failure", type=probability, default=None, metavar="F",
                   help="the paper's failing shutter: every present-* action fails with probability F "
                        "and then changes nothing (0 <= F < 1)")
    p.add_argument("--failure-model", default=None, metavar="FILE",
                   help="TOML file with a [failure] table of action schema = probability")


def failure_model_from_args(args, task):
    """The failure model the options name (``()`` for none); both options at once is an error."""
    from jaxpne.search import outcomes

    if args.shutter_failure is not None and args.failure_model is not None:
        raise PlanningInputError("give --shutter-failure or --failure-model, not both", "--failure-model")
    if args.failure_model is not None:
        return outcomes.load_failure_model(args.failure_model, task)
    if args.shutter_failure is not None:
        return outcomes.shutter_failure(task, args.shutter_failure)
    return ()


def _reduction(task, args):
    """``(task, reduction)``: AR from IK for the bearing task at ``--ar`` (as ``jaxpne plan`` does; the
    collision level's place conditions in the task), ``(task, None)`` for other tasks or ``--no-ar``."""
    from jaxpne.planning.kinematic_reduction import reduced_task, scene_covers

    if args.no_ar or not (args.bearings is not None or scene_covers(task, None)):
        return task, None
    return reduced_task(task, args.bearings, None, args.ar or "grasp")


def cmd_execute(args, task_from_args) -> int:
    if args.motion or args.slip is not None:
        from jaxpne.apps.cmd.execute_motion import execute_motion_main

        return execute_motion_main(args, task_from_args, failure_model_from_args)
    for name, value in (("--out", args.out), ("--mode", args.mode)):
        if value is not None:
            raise PlanningInputError(f"{name} needs --motion (the closed loop on the motion level)", name)
    from jaxpne.planning.execute import POLICIES, execute_runs, summarize

    task, reduction = _reduction(task_from_args(args), args)
    model = failure_model_from_args(args, task)
    config = paper_config(args, failure=model if args.plan_model == "stochastic" else ())
    args.engine = args.engine or "jax"
    policies = POLICIES if args.policy == "both" else (args.policy,)
    report = {"task": task.name, "failure_model": [list(x) for x in model], "plan_model": args.plan_model,
              "beta": config.beta, "max_nodes_per_search": config.max_nodes, "policies": {}}
    for policy in policies:
        records = execute_runs(task, reduction, config, model, policy, args.runs, args.world_seed,
                               args.engine, progress=not args.json)
        report["policies"][policy] = summarize(records)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"task {task.name}: {args.runs} runs per policy, world failure model "
              f"{dict(model) or 'none'}, planner model {args.plan_model}, beta {config.beta}, "
              f"at most {config.max_nodes} nodes per search")
        for policy, s in report["policies"].items():
            extra = "-" if s["mean_extra_actions"] is None else f"{s['mean_extra_actions']:.2f}"
            print(f"  {policy:8s} success {s['successes']}/{s['runs']} ({100 * s['success_rate']:.1f} %), "
                  f"extra actions {extra}, world failures {s['mean_world_failures']:.2f}, "
                  f"replans {s['mean_replans']:.2f}, resumed on the plan path {s['mean_resumed']:.2f}, "
                  f"largest search {s['max_nodes_per_search']} nodes, {s['mean_time_s']:.3f} s per run")
            for reason in s["failure_reasons"]:
                print(f"    failed runs: {reason}")
    ok = all(s["successes"] == s["runs"] for s in report["policies"].values())
    return EXIT_OK if ok else EXIT_NO_PLAN


def cmd_tree(args, task_from_args) -> int:
    from jaxpne.search import check_plan, numpy_engine
    from jaxpne.apps.eval.tree_plot import draw_tree, tree_graph

    outputs = [(p, o) for p, o in ((args.svg, "--svg"), (args.png, "--png")) if p is not None]
    if not outputs:
        raise PlanningInputError("give --svg FILE or --png FILE (or both)", "tree")
    for path, option in outputs:
        check_output_file(path, option)
    task, reduction = _reduction(task_from_args(args), args)
    model = failure_model_from_args(args, task)
    config = paper_config(args, failure=model)
    result, tree = numpy_engine.search(task, config, reduction, return_tree=True)
    check_plan(task, result, reduction)
    graph = tree_graph(tree.parent, tree.action, tree.level, tree.reward, result.plan_nodes, task.action_names)
    title = (f"{task.name}: beta = {config.beta}, D = {result.D}, "
             + (f"plan of {result.L} actions" if result.solved else f"no plan ({result.reason})")
             + (f", failures {dict(model)}" if model else ""))
    from jaxpne.core.inputs import OutputFiles

    with OutputFiles() as files:  # --svg and --png together, or neither
        written = [draw_tree(graph, path, title, files=files) for path, _ in outputs]
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK


def paper_config(args, **fixed):
    """The paper's preset with ``--beta`` / ``--max-nodes`` / ``--seed`` where given (the paper's
    stochastic claim, Sec. III-D, is about its own settings)."""
    from jaxpne.search import SearchConfig

    given = {name: getattr(args, name) for name in ("beta", "max_nodes", "seed") if getattr(args, name) is not None}
    return SearchConfig.for_mode("paper", **given, **fixed)


def add_parsers(sub, task_args, task_from_args) -> None:
    """``jaxpne execute`` and ``jaxpne tree``; ``task_args(p)`` adds DOMAIN PROBLEM / --bearings."""
    p = sub.add_parser("execute", help="closed-loop execution in a simulated world that fails: plan, act, "
                                       "observe, replan")
    task_args(p)
    add_failure_args(p)
    p.add_argument("--runs", type=arg_types.integer(1, MAX_RUNS), default=100, metavar="K", help="runs (default 100)")
    p.add_argument("--policy", choices=("reuse", "scratch", "both"), default="both",
                   help="on a deviation: resume on the kept tree's plan path when the observed state is "
                        "on it (reuse) or always search again (scratch); default both, measured apart")
    p.add_argument("--plan-model", choices=("stochastic", "deterministic"), default="stochastic",
                   help="whether the planner simulates the failures too (default) or plans as if "
                        "nothing failed")
    p.add_argument("--beta", type=arg_types.beta, default=None, help="bridging factor (default: the paper's)")
    p.add_argument("--max-nodes", type=arg_types.max_nodes, default=None,
                   help="node limit per search (default: the paper's)")
    p.add_argument("--seed", type=arg_types.seed, default=0, help="planner seed (default 0)")
    p.add_argument("--world-seed", type=arg_types.seed, default=1,
                   help="seed of the world's own random stream (default 1)")
    p.add_argument("--engine", choices=ENGINES, default=None,
                   help="search engine (default jax; with --motion auto)")
    p.add_argument("--no-ar", action="store_true", help="no action reduction")
    add_ar_arg(p, default=None)
    p.add_argument("--json", action="store_true")
    g = p.add_argument_group("closed loop on the motion level (docs/motion.md, \"The closed loop\")")
    g.add_argument("--motion", action="store_true",
                   help="execute every step as a collision-free trajectory from the arms' current configuration "
                        "in the cell (--bearings B, the cell reading, AR at the collision level); implied by --slip")
    g.add_argument("--slip", type=slip_probability, default=None, metavar="P",
                   help="a held bearing slips out of the gripper during a transit with probability P (0 <= P <= 1): "
                        "re-localized by the cameras, replanned from there")
    g.add_argument("--mode", choices=MODES, default=None,
                   help="search mode with --motion (default: the command line's default mode; without --motion "
                        "the paper's settings are used)")
    g.add_argument("--camera-seed", type=arg_types.seed, default=0,
                   help="seed of the simulated cameras' first look (the bearings' jitter; default 0, as jaxpne cell)")
    g.add_argument("--jitter-mm", type=arg_types.real(0.0, 20.0), default=3.0,
                   help="each bearing starts up to this far from its spot, 0 to 20 (default 3)")
    g.add_argument("--out", default=None, metavar="FILE", help="write the runs and the totals as JSON (atomically)")
    g.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=lambda args: cmd_execute(args, task_from_args))

    p = sub.add_parser("tree", help="draw a search tree (levels, sub-goal nodes, the plan) as SVG or PNG")
    task_args(p)
    add_failure_args(p)
    p.add_argument("--beta", type=arg_types.beta, default=None, help="bridging factor (default: the paper's)")
    p.add_argument("--max-nodes", type=arg_types.integer(1, MAX_TREE_NODES), default=300,
                   help=f"node limit (default 300, at most {MAX_TREE_NODES}: larger drawings are unreadable)")
    p.add_argument("--seed", type=arg_types.seed, default=None)
    p.add_argument("--no-ar", action="store_true", help="no action reduction")
    add_ar_arg(p)
    p.add_argument("--svg", default=None, metavar="FILE")
    p.add_argument("--png", default=None, metavar="FILE")
    p.set_defaults(func=lambda args: cmd_tree(args, task_from_args))



def add_ar_arg(p, default: str | None = "grasp") -> None:
    """``--ar`` of the commands that plan on the bearing task besides ``jaxpne plan`` (``execute``:
    ``default=None``, grasp without --motion, collision with it)."""
    p.add_argument("--ar", choices=("grasp", "approach", "collision"), default=default,
                   help="action reduction level (default grasp, execute --motion: collision; collision: the place conditions too, as "
                        "jaxpne plan --ar collision, docs/motion.md)")
