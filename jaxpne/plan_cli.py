"""``jaxpne plan``: its options, the search configuration they make, and the run."""

from __future__ import annotations

import argparse
import math

from jaxpne import cli_args, stochastic_cli
from jaxpne.cli_task import add_task_args, check_task_files, task_from_args
from jaxpne.errors import EXIT_NO_PLAN, EXIT_OK
from jaxpne.inputs import check_output_file, write_output_text
from jaxpne.localize_cli import add_detections_arg
from jaxpne.search.config import DEFAULT_MODE, MODES


def search_config(args):
    """The :class:`SearchConfig` of a parsed ``jaxpne plan`` command line."""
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
    if args.plan_out:  # before the search, so a bad path does not cost the plan
        check_output_file(args.plan_out, "--plan-out")
    check_task_files(args)

    from jaxpne.limits import check_search_memory
    from jaxpne.planner import plan_task
    from jaxpne.search.compile_cache import enable_compilation_cache, enable_whole_loop_kernels

    enable_compilation_cache()
    enable_whole_loop_kernels()  # opt in: later runs load the compiled search instead of compiling
    scene = cli_args.load_scene_checked(args.scene)
    task = task_from_args(args, scene)
    config = search_config(args).replace(failure=stochastic_cli.failure_model_from_args(args, task))
    check_search_memory(task, config.max_nodes, state_rows=3 if config.relaxed_recompute or config.novelty_prune else 1)
    plan_scene = args.scene
    if args.detections is not None:  # the bearings where the detections put them (docs/motion.md)
        from jaxpne.kinematic_reduction import infer_num_bearings
        from jaxpne.localize_cli import detected_scene
        from jaxpne.playback.plan_input import initial_spots

        plan_scene = detected_scene(args.detections, scene, initial_spots(task),
                                    args.bearings or infer_num_bearings(task, scene))
    outcome = plan_task(task, config, engine=args.engine, bearings=args.bearings, use_ar=not args.no_ar,
                        scene=plan_scene, ar_level=args.ar, shorten=args.shorten)
    if args.plan_out and outcome.result.solved:
        from jaxpne.plans import format_ipc

        write_output_text(args.plan_out, format_ipc(task, outcome.plan), "--plan-out")
    if args.json:
        import json  # here, not at the top: a plain run does not need it (start-up, docs/performance.md)

        print(json.dumps(outcome.to_dict(), indent=2))
    else:
        print(outcome.human_report())
    return EXIT_OK if outcome.result.solved else EXIT_NO_PLAN


def add_parser(sub) -> None:
    """The ``plan`` sub-command on ``sub`` (an argparse sub-parsers object)."""
    p = sub.add_parser("plan", help="plan with MCTS + PNE (bearing task: action reduction by IK on)")
    add_task_args(p)
    p.add_argument("--beta", type=cli_args.beta, default=None,
                   help="bridging factor; 0 = plain UCT (default 0; --mode paper: 5)")
    p.add_argument("--c", type=cli_args.c, default=math.sqrt(2), help="UCT exploration constant (default sqrt 2)")
    p.add_argument("--kappa", type=cli_args.kappa, default=3.0,
                   help="exponent of the repetition term sigma (default 3)")
    p.add_argument("--mode", choices=MODES, default=DEFAULT_MODE,
                   help="dual (default): width-based PNE in BFWS's dual configuration, a pruned width-1 pass "
                        "and then the complete width-2 search, the relaxed plan recomputed where a sub-goal is "
                        "reached; the default because it solved the most: 51 of the 58 IPC problems of ../shared "
                        "the front end reads within 30 s, against 50 for robust, and every bearing reading "
                        "b = 1..16 (docs/search.md); robust: the same search in one pass, R from the initial state; "
                        "paper: the paper's PNE (beta 5, 30000 nodes; Table I)")
    p.add_argument("--max-nodes", type=cli_args.max_nodes, default=None,
                   help="node limit (default 1000000, per pass of --mode dual; --mode paper: 30000)")
    p.add_argument("--seed", type=cli_args.seed, default=None, help="random tie-break seed (default: lowest index)")
    p.add_argument("--engine", choices=("auto", "jax", "reference"), default="auto",
                   help="search engine; both build the same tree. auto (default): the reference engine "
                        "(no JAX import, no compile) up to 10^5 nodes (10^4 with a JAX accelerator), then JAX")
    p.add_argument("--prune-repeated", action="store_true",
                   help="beyond the paper: skip children whose state repeats an ancestor's (docs/performance.md)")
    p.add_argument("--sigma-per-schema", action="store_true",
                   help="beyond the paper: count repetitions per action schema for sigma")
    p.add_argument("--anytime", action="store_true",
                   help="beyond the paper: search on to the node limit and return the shortest plan")
    p.add_argument("--shorten", action=argparse.BooleanOptionalAction, default=None,
                   help="post-process the plan found: cut repeated states, then greedy action elimination "
                        "(L before and after are reported; default: on, off in --mode paper)")
    p.add_argument("--no-ar", action="store_true",
                   help="no action reduction (the paper's UCT column); the plan is then checked against IK")
    p.add_argument("--scene", default=None,
                   help="scene file for action reduction (default: the shipped bearing cell); AR applies "
                        "whenever the scene describes every action schema of the task")
    p.add_argument("--ar", choices=("grasp", "approach", "collision"), default="grasp",
                   help="action reduction level: grasp pose IK (default, Table I), + approach/retreat IK, "
                        "+ collision-free grasp (one a bearing on another spot would block: only while that spot is clear, "
                        "docs/motion.md)")
    add_detections_arg(p, plan=True)
    p.add_argument("--plan-out", default=None, help="write the plan here in IPC format")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    stochastic_cli.add_failure_args(p)
    p.set_defaults(func=cmd_plan)
