"""Localization targets: the position error over 100 random layouts (1 mm depth noise), the
calibration of the detector's uncertainty, and plans made and motion-planned on the estimated poses.

    python scripts/bench_localization.py [--bearings 1 2] [--seeds 0 1 2] [--jitter-mm 3] [--ar grasp]

Per (b, seed): the bearings of the default placement lie up to ``--jitter-mm`` off their spots
(:func:`kinematics.cell.localization.localize`, the simulated depth cameras and the OpenCV detector), the
detections go through the detections file into the scene (:func:`kinematics.cell.detections.apply_detections`),
the default search plans with AR on those poses, and :func:`jaxpne.apps.cmd.motion_cmd.plan_motion` plans every
step (a failing step counted and skipped, as in ``scripts/bench_motion.py``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def calibration(scene, seeds=range(10), jitter_m=0.003) -> tuple[float, float, float]:
    """Fractions of the per-axis position errors within 1 and 2 sigma_m, and the largest error (m),
    over the default placement of 9 bearings."""
    from jaxpne.problems.bearing import default_placement
    from kinematics.cell.localization import localize

    ratios, worst = [], 0.0
    for seed in seeds:
        loc = localize(scene, default_placement(9), seed=seed, jitter_m=jitter_m)
        for d in loc.detections:
            error = np.asarray(d.position) - loc.true_xyz[d.bearing]
            ratios += list(np.abs(error[:2]) / d.sigma_m)
            worst = max(worst, float(np.linalg.norm(error)))
    ratios = np.array(ratios)
    return float(np.mean(ratios <= 1)), float(np.mean(ratios <= 2)), worst


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bearings", type=int, nargs="*", default=[1, 2])
    parser.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2])
    parser.add_argument("--jitter-mm", type=float, default=3.0)
    parser.add_argument("--ar", default="grasp", choices=("grasp", "approach", "collision"))
    args = parser.parse_args(argv)

    from jaxpne.problems.bearing import bearing_task, default_placement
    from jaxpne.cli import build_parser
    from jaxpne.apps.cmd.plan_cmd import search_config
    from jaxpne.apps.cmd.localize_cmd import detected_scene
    from jaxpne.apps.cmd.motion_cmd import plan_motion
    from jaxpne.planning.planner import plan_task
    from jaxpne.core.inputs import write_output_text
    from kinematics.cell.detections import detections_text
    from kinematics.cell.localization import layout_accuracy, localize
    from kinematics.cell.scene import load_scene

    scene = load_scene()
    t0 = time.perf_counter()
    errors, missed = layout_accuracy(scene, layouts=100, seed=0)
    print(f"localization, 100 random layouts (4 bearings on a table, 1 mm depth noise, 2 % missing pixels): "
          f"{len(errors)} found, {missed} missed, error p95 {np.percentile(errors, 95) * 1e3:.2f} mm, "
          f"max {errors.max() * 1e3:.2f} mm ({time.perf_counter() - t0:.1f} s)")
    one, two, worst = calibration(scene)
    print(f"uncertainty, default placement of 9 bearings x 10 seeds: {one:.0%} of the per-axis errors within "
          f"1 sigma_m, {two:.0%} within 2 (a Gaussian: 68 %, 95 %); largest error {worst * 1e3:.2f} mm")
    print("| b | seed | detected | error max [mm] | plan | steps planned / all | first failure | plan + motion [s] |")
    print("|---|---|---|---|---|---|---|---|")
    for b in args.bearings:
        for seed in args.seeds:
            t0 = time.perf_counter()
            placement = default_placement(b)
            loc = localize(scene, placement, seed=seed, jitter_m=args.jitter_mm / 1e3)
            err = max(float(np.linalg.norm(np.asarray(d.position) - loc.true_xyz[d.bearing])) for d in loc.detections)
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / "det.json"
                write_output_text(path, detections_text(loc.detections, scene.name), "detections")
                det_scene = detected_scene(path, scene, placement, b)
            config = search_config(build_parser().parse_args(["plan", "--bearings", str(b), "--mode", "paper"]))
            outcome = plan_task(bearing_task(b), config, bearings=b, scene=det_scene, ar_level=args.ar)
            if not outcome.result.solved:
                print(f"| {b} | {seed} | {len(loc.detections)}/{b} | {err * 1e3:.2f} | none ({outcome.result.reason}) "
                      "| | | |", flush=True)
                continue
            names = outcome.plan_names
            result = plan_motion(names, b, det_scene, keep_going=True)
            first = str(result.failures[0]).split(":")[0] if result.failures else "none"
            print(f"| {b} | {seed} | {len(loc.detections)}/{b} | {err * 1e3:.2f} | {len(names)} steps, valid | "
                  f"{len(result.steps)} / {len(names)} | {first} | {time.perf_counter() - t0:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
