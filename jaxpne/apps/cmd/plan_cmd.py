"""``jaxpne plan``: its options, the search configuration they make, and the run."""

from __future__ import annotations

import argparse
import dataclasses

from jaxpne.apps.cmd import arg_types, stochastic_cmd
from jaxpne.apps.cmd.task_args import add_task_args, check_task_files, task_from_args
from jaxpne.core.errors import EXIT_NO_PLAN, EXIT_OK
from jaxpne.core.inputs import check_output_file, write_output_text
from jaxpne.apps.cmd.localize_cmd import add_detections_arg
from jaxpne.search.presets import (DEFAULT_ENGINE, DEFAULT_MODE, ENGINES, MODES, PRESETS, SHORTEN_BY_DEFAULT,
                                   USER_SETTINGS)


def search_config(args):
    """The :class:`SearchConfig` of a parsed ``jaxpne plan`` command line."""
    from jaxpne.search import SearchConfig

    # --mode picks the preset; the settings given on the command line override it (None, or a flag not
    # given, is False: the preset's value stays; `is`, since beta = 0 and seed = 0 are values too)
    options = {name: value for name in USER_SETTINGS
               if (value := getattr(args, name)) is not None and value is not False}
    return SearchConfig.for_mode(args.mode, **options)


def cmd_plan(args) -> int:
    if args.plan_out:  # before the search, so a bad path does not cost the plan
        check_output_file(args.plan_out, "--plan-out")
    check_task_files(args)

    from jaxpne.core.limits import check_search_memory
    from jaxpne.planning.planner import plan_task

    scene = arg_types.load_scene_checked(args.scene)
    task = task_from_args(args, scene)
    config = search_config(args).replace(failure=stochastic_cmd.failure_model_from_args(args, task))
    check_search_memory(task, config.max_nodes, state_rows=3 if config.relaxed_recompute or config.novelty_prune else 1)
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
    from jaxpne.search.config import SearchConfig  # the settings' own module: no NumPy, no JAX

    DEFAULTS = {f.name: f.default for f in dataclasses.fields(SearchConfig)}

    def preset_values(name: str) -> str:
        return "; ".join(f"--mode {mode}: {preset.get(name, DEFAULTS[name])}" for mode, preset in PRESETS.items())

    p.add_argument("--mode", choices=MODES, default=DEFAULT_MODE,
                   help=f"search preset (default {DEFAULT_MODE}). dual: width-based PNE in BFWS's dual "
                        "configuration, a pruned width-1 pass and then the complete width-2 search, the relaxed "
                        "plan recomputed where a sub-goal is reached; the default because it solved the most "
                        "(51 of the 58 IPC problems of the dev and wide sets the front end reads within 30 s, "
                        "against 50 for robust, and every bearing reading b = 1..16; docs/search.md). "
                        "robust: the same search in one pass. paper: the paper's PNE (Table I). uct: plain UCT")
    p.add_argument("--beta", type=arg_types.beta, default=None,
                   help=f"bridging factor; 0 = plain UCT ({preset_values('beta')})")
    p.add_argument("--c", type=arg_types.c, default=None, help=f"UCT exploration constant (default {DEFAULTS['c']:.4g})")
    p.add_argument("--kappa", type=arg_types.kappa, default=None,
                   help=f"exponent of the repetition term sigma (default {DEFAULTS['kappa']:g})")
    p.add_argument("--max-nodes", type=arg_types.max_nodes, default=None,
                   help=f"node limit ({preset_values('max_nodes')})")
    p.add_argument("--seed", type=arg_types.seed, default=None, help="random tie-break seed (default: lowest index)")
    p.add_argument("--engine", choices=ENGINES, default=DEFAULT_ENGINE,
                   help=f"search engine; all build the same tree. auto (default {DEFAULT_ENGINE}): the NumPy "
                        "engine (no JAX import, no compile) up to 10^5 nodes (10^4 with a JAX accelerator), then JAX; "
                        "reference: the plain statement of the search, the oracle of the tests")
    p.add_argument("--prune-repeated-states", "--prune-repeated", dest="prune_repeated_states", action="store_true",
                   help="beyond the paper: skip children whose state repeats an ancestor's (docs/performance.md)")
    p.add_argument("--sigma-per-schema", action="store_true",
                   help="beyond the paper: count repetitions per action schema for sigma")
    p.add_argument("--anytime", action="store_true",
                   help="beyond the paper: search on to the node limit and return the shortest plan")
    p.add_argument("--shorten", action=argparse.BooleanOptionalAction, default=None,
                   help="post-process the plan found: cut repeated states, then greedy action elimination "
                        "(L before and after are reported; default: "
                        + ", ".join(f"{'on' if on else 'off'} in --mode {m}" for m, on in SHORTEN_BY_DEFAULT.items()) + ")")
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
