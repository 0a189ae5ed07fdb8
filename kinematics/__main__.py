"""``python -m kinematics.__main__ --bearings B [--scene FILE] [--no-cache] [--show-q] [--retries N]``.

The feasibility table of a scene, without the planner (``jaxpne ik`` prints the same report through
:func:`kinematics.ik.feasibility_report.print_feasibility`).
"""

from __future__ import annotations

import argparse
import sys

from kinematics.ik.batched_ik import SolverSettings
from kinematics.ik.feasibility_report import print_feasibility


def add_ik_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Arguments of the ``ik`` command."""
    parser.add_argument("--bearings", "-b", type=int, required=True, help="number of bearings b (spots per table)")
    parser.add_argument("--scene", default=None, help="scene TOML file (default: the shipped bearing cell)")
    parser.add_argument("--no-cache", action="store_true", help="solve again instead of reading the IK cache")
    parser.add_argument("--show-q", action="store_true", help="print the joint solutions")
    parser.add_argument("--retries", type=int, default=SolverSettings().num_retries, help="IK random restarts")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default: the command line) and print the feasibility table. Returns 0."""
    args = add_ik_arguments(argparse.ArgumentParser(prog="python -m kinematics.__main__")).parse_args(argv)
    return print_feasibility(args.bearings, scene_file=args.scene, use_cache=not args.no_cache,
                             show_q=args.show_q, num_retries=args.retries)


if __name__ == "__main__":
    sys.exit(main())
