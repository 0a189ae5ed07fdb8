"""``jaxpne localize`` (simulated cameras -> detections file) and ``--detections`` (plan / motion on it).

:func:`detected_scene` is what ``jaxpne plan --detections F`` and ``jaxpne motion --detections F`` run:
the file is read at the file boundary (:mod:`jaxpne.core.inputs`), checked and applied to the scene
(:mod:`kinematics.cell.detections`), and the bearings whose detected pose no robot reaches are named
before any search. Errors: a malformed file, or one that does not fit the problem (a bearing of the
problem not detected, a detected bearing the problem lacks, a bearing off its table or overlapping
another) exits 2 naming the file, line and bearing or field; a bearing out of reach exits 3 (no plan
can pick it), naming it and the global actions that have no IK solution.
"""

from __future__ import annotations

from jaxpne.apps.cmd import arg_types
from jaxpne.core.errors import EXIT_NO_PLAN, EXIT_OK, PlanningInputError, UnsolvableError
from jaxpne.core.inputs import check_output_file, read_input_text, write_output_text


def detected_scene(path, scene, placement: dict[str, str], num_bearings: int):
    """``scene`` with the bearings of ``placement`` (bearing -> spot) at their poses in the
    detections file ``path``; :class:`PlanningInputError` / :class:`UnsolvableError` as above."""
    from kinematics.cell.detections import DetectionsError, apply_detections, parse_detections, unreachable_bearings
    from kinematics.cell.global_actions import global_actions
    from kinematics.ik.batched_ik import solve_feasibility

    text, source = read_input_text(path, "detections file")
    try:
        detections = parse_detections(text, source)
        out = apply_detections(scene, detections, placement)
    except DetectionsError as err:
        raise PlanningInputError(err.detail, err.file, err.line) from None
    gas = global_actions(out, num_bearings)
    unreachable = unreachable_bearings(out, placement, solve_feasibility(out, gas), gas)
    if unreachable:
        places = out.places(num_bearings)
        raise UnsolvableError(f"{source}: out of reach at the detected pose: " + "; ".join(
            f"{b} at ({', '.join(f'{v:.3f}' for v in places[placement[b]].position)}) on {placement[b]}: no IK "
            f"solution for {', '.join(names)}" for b, names in unreachable.items()))
    return out


def add_detections_arg(p, plan: bool = False) -> None:
    """``--detections FILE`` of ``plan`` (the poses AR and the search use) or of ``motion`` / ``replay``."""
    p.add_argument("--detections", default=None, metavar="FILE", help=(
        "bearing poses measured by the cameras (jaxpne localize, docs/motion.md): AR and the plan use them "
        "instead of the scene's spot poses" if plan else
        "bearing poses measured by the cameras (give the file the plan was made with)"))


def add_parser(sub) -> None:
    p = sub.add_parser("localize", help="simulated depth cameras over the tables -> a detections file")
    p.add_argument("--bearings", type=arg_types.bearings, required=True, metavar="B",
                   help="the bearing task's bearings, each near its spot of the default placement")
    p.add_argument("--scene", default=None)
    p.add_argument("--out", required=True, help="the detections file to write (JSON, docs/motion.md)")
    p.add_argument("--seed", type=arg_types.seed, default=0, help="seed of the layout and the image noise (default 0)")
    p.add_argument("--jitter-mm", type=arg_types.real(0.0, 20.0), default=3.0,
                   help="each bearing lies up to this far from its spot, 0 to 20 (default 3)")
    p.add_argument("--noise-mm", type=arg_types.real(0.0, 10.0), default=1.0,
                   help="depth noise (1 sigma), 0 to 10 (default 1)")
    p.add_argument("--missing", type=arg_types.real(0.0, 0.5), default=0.02,
                   help="fraction of pixels without depth, 0 to 0.5 (default 0.02)")
    p.add_argument("--hide", action="append", default=[], metavar="BEARING",
                   help="a bearing covered from the camera (repeatable): it is there but not seen")
    p.set_defaults(func=localize_main)


def localize_main(args) -> int:
    """Simulate, detect, write the detections; exit 3 naming a bearing not found (the file then holds
    the others) or a bearing seen where the problem has none."""
    import numpy as np

    from jaxpne.problems.bearing import default_placement
    from kinematics.cell.detections import detections_text
    from kinematics.cell.localization import localize

    scene = arg_types.load_scene_checked(args.scene)
    arg_types.check_bearings(args.bearings, scene)
    check_output_file(args.out, "--out")
    placement = default_placement(args.bearings)
    for bearing in args.hide:
        if bearing.lower() not in placement:
            raise PlanningInputError(f"no bearing {bearing!r} in the task (bearings: {', '.join(placement)})", "--hide")
    try:
        loc = localize(scene, placement, seed=args.seed, jitter_m=args.jitter_mm / 1e3, noise_m=args.noise_mm / 1e3,
                       missing=args.missing, hidden=tuple(b.lower() for b in args.hide))
    except ValueError as err:  # no layout within the jitter keeps the bearings apart
        raise PlanningInputError(str(err), "--jitter-mm") from None
    meta = {"simulated": True, "seed": args.seed, "jitter_m": args.jitter_mm / 1e3, "noise_m": args.noise_mm / 1e3,
            "missing": args.missing, "hidden": sorted(args.hide)}
    write_output_text(args.out, detections_text(loc.detections, scene.name, meta), "--out")
    errors = []
    for d in loc.detections:
        error = float(np.linalg.norm(np.asarray(d.position) - loc.true_xyz[d.bearing]))
        errors.append(error)
        print(f"{d.bearing} near {placement[d.bearing]}: ({', '.join(f'{v:.4f}' for v in d.position)}) m, "
              f"sigma {d.sigma_m * 1e3:.2f} mm; {error * 1e3:.2f} mm from where it lies")
    summary = f"{len(loc.detections)} of {len(placement)} bearings detected"
    if errors:
        summary += f", position error max {max(errors) * 1e3:.2f} mm"
    print(f"{summary}; wrote {args.out}")
    if loc.not_found or loc.unmatched:
        for bearing in loc.not_found:
            print(f"jaxpne: not detected: {bearing} (near {placement[bearing]})")
        for table, xyz in loc.unmatched:
            print(f"jaxpne: a bearing seen on {table} at ({xyz[0]:.3f}, {xyz[1]:.3f}) is near no spot of the task's bearings")
        return EXIT_NO_PLAN
    return EXIT_OK
