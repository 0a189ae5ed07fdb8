#!/usr/bin/env python
"""Measure the paper's claim on stochastic outcomes (Sec. III-D) and closed-loop execution; writes the
"stochastic" section of docs/results.md and docs/stochastic_claim.png.

    python scripts/stochastic_table.py [--seeds 1000] [--curve-seeds 30] [--bearings 1 ... 9]
                                       [--runs 100] [--scratch-runs 20] [--out docs]
"""

import sys

from jaxpne.apps.eval.stochastic_claim import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
