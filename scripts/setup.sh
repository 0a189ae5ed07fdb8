#!/usr/bin/env bash
# Install jaxpne and everything it needs into ./.venv (idempotent).
# torch is pinned to 2.13.0 first: an unpinned torch would pull a multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q torch==2.13.0
.venv/bin/python -m pip install -q -e ".[test,browser,peers,motion,sweep,up]"
# An editable install leaves the project's own modules without bytecode, and where PYTHONDONTWRITEBYTECODE
# is set Python never writes it, so every command would compile ~80 modules again (~0.4 s of each run,
# docs/performance.md); Python still reads bytecode compiled here, and recompiles a module it finds stale.
.venv/bin/python -m compileall -q jaxpne kinematics >/dev/null
# LAPKT (BFWS, SIW) grounds with tarski, which calls Debian's gringo.
# Only the peer comparison needs it: without root (or apt) set-up goes on and says so.
if ! command -v gringo >/dev/null 2>&1; then
  if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq gringo >/dev/null
  else
    echo "note: gringo not installed (needs root: apt-get install gringo); LAPKT peers (BFWS, SIW) will not run" >&2
  fi
fi
.venv/bin/python -c "import jax, torch, pytorch_kinematics, meshcat, pddl, coal, ompl.geometric, ruckig, cv2; print('jaxpne set up: jax', jax.__version__, '| torch', torch.__version__)"
