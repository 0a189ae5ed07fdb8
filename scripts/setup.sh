#!/usr/bin/env bash
# Install jaxpne and everything it needs into ./.venv (idempotent).
# torch is pinned to 2.13.0 first: an unpinned torch would pull a multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q torch==2.13.0
.venv/bin/python -m pip install -q -e ".[test,browser,peers,motion]"
.venv/bin/python -c "import jax, torch, pytorch_kinematics, meshcat, pddl, coal, ompl.geometric, ruckig, cv2; print('jaxpne set up: jax', jax.__version__, '| torch', torch.__version__)"
