"""``jaxpne plan``: its options, the search configuration they make, and the run."""

from __future__ import annotations

import argparse
import math

from jaxpne.apps.cmd import arg_types, stochastic_cmd
from jaxpne.apps.cmd.task_args import add_task_args, check_task_files, task_from_args
from jaxpne.core.errors import EXIT_NO_PLAN, EXIT_OK
from jaxpne.core.inputs import check_output_file, write_output_text
from jaxpne.apps.cmd.localize_cmd import add_detections_arg


DEFAULT_MODE = "paper"  # jaxpne plan's --mode (and jaxpne cell's)
# the search options' defaults of jaxpne plan, also those of the commands that do not expose them
SEARCH_OPTION_DEFAULTS = dict(c=math.sqrt(2), kappa=3.0, seed=None, prune_repeated=False, sigma_per_schema=False,
                              anytime=False)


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

    from jaxpne.core.limits import check_search_memory
    from jaxpne.planning.planner import plan_task
    from jaxpne.search.jax.compile_cache import enable_compilation_cache, enable_whole_loop_kernels

    enable_compilation_cache()
    enable_whole_loop_kernels()  # opt in: later runs load the compiled search instead of compiling
    scene = arg_types.load_scene_checked(args.scene)
    task = task_from_args(args, scene)
    config = search_config(args).replace(failure=stochastic_cmd.failure_model_from_args(args, task))
    check_search_memory(task, config.max_nodes)
    plan_scene = args.scene
    if args.detections is not None:  # the bearings where the detections put them (docs/motion.md)
        from jaxpne.planning.kinematic_reduction import task_spots_per_table
        from jaxpne.apps.cmd.localize_cmd import detected_scene
        from jaxpne.apps.playback.plan_input import initial_spots

        plan_scene = detected_scene(args.detections, scene, initial_spots(task),
                                    args.bearings or task_spots_per_table(task, scene))
    outcome = plan_task(task, config, engine=args.engine, bearings=args.bearings, use_ar=not args.no_ar,
                        scene=plan_scene, ar_level=args.ar, shorten=args.shorten)
    if args.plan_out and outcome.result.solved:
        from jaxpne.core.plans import format_ipc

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
    p.add_argument("--beta", type=arg_types.beta, default=None,
                   help="bridging factor; 0 = plain UCT (default 5; --mode robust: 0)")
    p.add_argument("--c", type=arg_types.c, default=SEARCH_OPTION_DEFAULTS["c"], help="UCT exploration constant (default sqrt 2)")
    p.add_argument("--kappa", type=arg_types.kappa, default=SEARCH_OPTION_DEFAULTS["kappa"],
                   help="exponent of the repetition term sigma (default 3)")
    p.add_argument("--mode", choices=("paper", "robust"), default=DEFAULT_MODE,
                   help="paper: the paper's PNE (default); robust: width-based PNE for general STRIPS tasks "
                        "(novelty 2, 10^6 nodes, plan shortening; docs/search.md)")
    p.add_argument("--max-nodes", type=arg_types.max_nodes, default=None,
                   help="node limit (default 30000; --mode robust: 1000000)")
    p.add_argument("--seed", type=arg_types.seed, default=None, help="random tie-break seed (default: lowest index)")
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
                        "(L before and after are reported; default: on in --mode robust, off in paper)")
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
    stochastic_cmd.add_failure_args(p)
    p.set_defaults(func=cmd_plan)
