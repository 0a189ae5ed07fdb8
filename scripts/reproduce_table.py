#!/usr/bin/env python
"""Regenerate the paper's Table I next to the published numbers (same as `jaxpne table`).

    python scripts/reproduce_table.py [--bearings 1 2 ...] [--out docs]
"""

import sys

from jaxpne.cli import main

if __name__ == "__main__":
    sys.exit(main(["table", *sys.argv[1:]]))
