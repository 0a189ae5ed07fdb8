"""The ``jaxpne`` entry point (``python -m jaxpne.cli`` and the console script): the command line lives in
:mod:`jaxpne.apps.cmd.main`."""

from jaxpne.apps.cmd.main import build_parser, main

__all__ = ["build_parser", "main"]

if __name__ == "__main__":
    raise SystemExit(main())
