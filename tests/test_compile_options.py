"""How the JAX engine has XLA:CPU compile its search loops (each as one kernel), chosen by the engine itself."""

import json
import os
import subprocess
import sys

import pytest

from jaxpne.search.jax import compile_cache

# A fresh process: what XLA_FLAGS hold once the engine is imported, whether a second request adds
# anything, and the buffer size from which the engine walks the tree (0: one whole loop).
PROBE = """
import json, os, sys
if sys.argv[1] == "jax-first":  # JAX's CPU client exists before the engine is imported
    import jax.numpy as jnp
    jnp.zeros(1).block_until_ready()
import jaxpne.search.jax
from jaxpne.search.jax import compile_cache, host
flags = os.environ.get("XLA_FLAGS", "")
print(json.dumps({"flags": flags, "again": compile_cache.enable_whole_loop_kernels(),
                  "whole": compile_cache.whole_loop_kernels_requested(), "walk_from": host.default_walk_from()}))
"""


def probe(env_update, order="engine-first"):
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    env.update(env_update, JAX_PLATFORMS="cpu")
    out = subprocess.run([sys.executable, "-c", PROBE, order], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_importing_the_engine_chooses_whole_loop_kernels_once():
    seen = probe({})
    assert seen["flags"].split() == [compile_cache.WHOLE_LOOP_FLAG]
    assert seen["again"] is False and seen["whole"] is True and seen["walk_from"] == 0


def test_the_engine_keeps_the_users_backend_options():
    own = "--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=5"
    seen = probe({"XLA_FLAGS": own})
    assert seen["flags"] == own and seen["whole"] is False
    from jaxpne.search.jax.kernel import WALK_FROM

    assert seen["walk_from"] == WALK_FROM  # the op-by-op loops: the scanned small buffers first


def test_an_engine_imported_after_jax_started_runs_the_op_by_op_loops():
    seen = probe({}, order="jax-first")
    from jaxpne.search.jax.kernel import WALK_FROM

    assert seen["flags"] == "" and seen["whole"] is False and seen["walk_from"] == WALK_FROM


def test_this_test_process_runs_the_loops_the_command_line_runs():
    """No test module starts JAX before the engine is imported (the suite would then compile the
    op-by-op ladder of four loops instead of one)."""
    assert compile_cache.whole_loop_kernels_requested()


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
def test_search_with_the_option_builds_the_same_tree():
    code = """
import json
from jaxpne.problems.bearing import bearing_task
from jaxpne.search import SearchConfig, run_search
r = run_search(bearing_task(2), SearchConfig.robust(max_nodes=3000), engine="jax")
print(json.dumps([r.D, list(r.plan), r.reason]))
"""
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    env["JAX_PLATFORMS"] = "cpu"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    D, plan, reason = json.loads(out.stdout.strip().splitlines()[-1])
    from jaxpne.problems.bearing import bearing_task
    from jaxpne.search import SearchConfig, run_search

    ref = run_search(bearing_task(2), SearchConfig.robust(max_nodes=3000), engine="reference")
    assert (D, plan, reason) == (ref.D, list(ref.plan), ref.reason)


def loops_compiled_whole(cases):
    """``{"name walk": (loops, loops compiled as one kernel)}`` for ``cases`` = ``[(config name, walk)]``
    (walk 0: one full-size loop; ``"ladder"``: the scanned small buffers first), in a fresh process
    (the engine's own choice: the whole-loop option)."""
    code = """
import json, sys
from jaxpne.search.jax import compile_cache
from jaxpne.problems.bearing import bearing_task
from jaxpne.search import SearchConfig
from jaxpne.search.jax import host as jax_search
task, out = bearing_task(2), {}
configs = {"paper": SearchConfig(beta=5, max_nodes=3000), "seeded": SearchConfig(beta=5, max_nodes=3000, seed=3),
           "robust": SearchConfig.robust(max_nodes=3000),
           "prune": SearchConfig(beta=5, max_nodes=3000, prune_repeated_states=True)}
for name, walk in json.loads(sys.argv[1]):
    jax_search.run_jax(task, [configs[name]], walk_from=0 if walk == 0 else jax_search.WALK_FROM)
    fn = list(jax_search._COMPILED.values())[-1]
    out[f"{name} {walk}"] = compile_cache.search_loops_as_one_kernel(fn.as_text())
print(json.dumps(out))
"""
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    env["JAX_PLATFORMS"] = "cpu"
    out = subprocess.run([sys.executable, "-c", code, json.dumps(cases)], capture_output=True, text=True, env=env,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


# XLA:CPU leaves a loop op by op when its body holds a scatter, a sort or a library fusion; one such
# op in the search loop (the children's compaction was a scatter) costs ~4x per expansion. The
# default suite compiles three loops (~5 s each): the paper's and the robust mode's full-size loop
# (what the command line runs) and a seeded ladder (the scanned buffers and the priority path).
@pytest.mark.parametrize("cases", [
    pytest.param([("paper", 0), ("robust", 0), ("seeded", "ladder")], marks=pytest.mark.slow, id="command-line-loops"),
    pytest.param([(name, walk) for name in ("paper", "seeded", "robust", "prune") for walk in (0, "ladder")],
                 marks=pytest.mark.slow, id="every-mode-both-walks"),
])
def test_search_loops_compile_as_one_kernel_with_the_option(cases):
    seen = loops_compiled_whole(cases)
    assert sorted(seen) == sorted(f"{name} {walk}" for name, walk in cases)
    for name, (loops, whole) in seen.items():
        assert loops >= 1 and whole == loops, (name, loops, whole)
    assert seen["paper 0"] == [1, 1]


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
def test_compiled_searches_are_kept_only_on_opt_in(tmp_path):
    """The persistent compilation cache holds XLA executables (compiled code): the command line
    keeps none by default, and keeps them with ``--compile-cache``."""
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", compile_cache.COMPILE_CACHE_ENV)}
    env.update(JAX_PLATFORMS="cpu")
    for opt_in in (False, True):
        folder = tmp_path / f"cache-{opt_in}"
        env["JAXPNE_CACHE_DIR"] = str(folder)
        cmd = [sys.executable, "-m", "jaxpne.cli", "plan", "--bearings", "1", "--engine", "jax", "--mode", "paper",
               "--max-nodes", "500", *(["--compile-cache"] if opt_in else [])]
        out = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
        assert out.returncode == 0, out.stderr
        kept = list((folder / "jax").glob("*")) if (folder / "jax").is_dir() else []
        assert bool(kept) is opt_in, (opt_in, kept)


def test_the_default_cache_folder_needs_the_opt_in(monkeypatch, tmp_path):
    monkeypatch.setenv("JAXPNE_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv(compile_cache.COMPILE_CACHE_ENV, raising=False)
    assert compile_cache.default_cache_dir() is None
    monkeypatch.setenv(compile_cache.COMPILE_CACHE_ENV, "0")
    assert compile_cache.default_cache_dir() is None
    monkeypatch.setenv(compile_cache.COMPILE_CACHE_ENV, "1")
    assert compile_cache.default_cache_dir() == str(tmp_path / "jax")
    monkeypatch.setenv("JAXPNE_NO_CACHE", "1")
    assert compile_cache.default_cache_dir() is None
