"""Lanes sharded over 2 host devices give exactly the results of one device.

Host devices must be requested before JAX starts, so the check runs in a subprocess with
``XLA_FLAGS=--xla_force_host_platform_device_count=2``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

CHILD = r"""
import json, jax
from jaxpne.problems.bearing import bearing_task
from jaxpne.core.reduction import ActionReduction
from jaxpne.search import SearchConfig, run_search_batch
from jaxpne.search.jax import host as jax_search
import numpy as np

task = bearing_task(2)
# A reduction that removes some actions, so AR's arrays are sharded with the rest.
feasible = np.ones(4, bool); feasible[1] = False
globals_ = np.full((task.num_actions, 1), -1, np.int32); globals_[::7, 0] = np.arange(task.num_actions)[::7] % 4
reduction = ActionReduction(("g0", "g1", "g2", "g3"), globals_, feasible)
configs = [SearchConfig(beta=5, max_nodes=1500, seed=s) for s in range(4)] + [
    SearchConfig(beta=2, max_nodes=1200), SearchConfig(beta=0, max_nodes=800, c=0.7, kappa=2.0),
    SearchConfig(beta=1, max_nodes=1000, sigma_per_schema=True)]   # 7 lanes: one padding lane on 2 devices

def key(r):
    return [r.solved, r.reason, r.plan, r.D, r.A, r.I, r.num_expansions, r.max_subgoals]

out = {"devices": jax.device_count()}
for name, red in (("plain", None), ("reduced", reduction)):
    one = run_search_batch(task, configs, red, devices=1)
    two = run_search_batch(task, configs, red)           # default: every device JAX sees
    out[name] = {"one": [key(r) for r in one], "two": [key(r) for r in two]}
out["meshes"] = sorted({str(k[2]) for k in jax_search._COMPILED})
print("RESULT " + json.dumps(out))
"""


# slow step: a sharded compile of its own (the lanes' results are checked unsharded in test_search_batch)
@pytest.mark.slow
def test_two_host_devices_give_the_unsharded_results():
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2", JAX_PLATFORMS="cpu",
               PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    proc = subprocess.run([sys.executable, "-c", CHILD], env=env, cwd=ROOT, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = next(x for x in proc.stdout.splitlines() if x.startswith("RESULT "))
    out = json.loads(line[len("RESULT "):])
    assert out["devices"] == 2
    assert "(0, 1)" in out["meshes"] and "None" in out["meshes"]  # both paths were compiled and run
    for name in ("plain", "reduced"):
        assert out[name]["two"] == out[name]["one"], name
        assert any(r[0] for r in out[name]["one"])  # some lane solves, so plans are compared too


def test_device_count_is_checked():
    from jaxpne.search.jax.sharding import lane_devices

    assert len(lane_devices(1)) == 1
    with pytest.raises(ValueError, match="devices must be in"):
        lane_devices(5)
