"""``jaxpne ik --bearings B [--scene FILE] [--no-cache] [--show-q]``: the feasibility table of a scene."""

from __future__ import annotations

import argparse
import sys

from kinematics.ik import SolverSettings
from kinematics.report import cli_ik as report_cli_ik


def add_ik_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Arguments of the ``ik`` command (for the CLI owner's sub-parser)."""
    parser.add_argument("--bearings", "-b", type=int, required=True, help="number of bearings b (spots per table)")
    parser.add_argument("--scene", default=None, help="scene TOML file (default: the shipped bearing cell)")
    parser.add_argument("--no-cache", action="store_true", help="solve again instead of reading the IK cache")
    parser.add_argument("--show-q", action="store_true", help="print the joint solutions")
    parser.add_argument("--retries", type=int, default=SolverSettings().num_retries, help="IK random restarts")
    return parser


def cli_ik(args) -> int:
    """Run the ``ik`` command; ``args`` is an argparse namespace or a list of strings. Returns 0.

    (The keyword form, :func:`kinematics.report.cli_ik`, is what ``jaxpne ik`` calls.)
    """
    if args is None or isinstance(args, (list, tuple)):
        args = add_ik_arguments(argparse.ArgumentParser(prog="jaxpne ik")).parse_args(args)
    return report_cli_ik(
        args.bearings,
        scene_file=getattr(args, "scene", None),
        use_cache=not getattr(args, "no_cache", False),
        show_q=getattr(args, "show_q", False),
        num_retries=getattr(args, "retries", None),
    )


if __name__ == "__main__":
    sys.exit(cli_ik(sys.argv[1:]))
