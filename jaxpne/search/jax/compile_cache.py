"""JAX's persistent compilation cache: off unless the user opts in.

Its entries are XLA executables, compiled code in JAX's own format, where every other cache of the
project holds data only (:mod:`jaxpne.core.caches`). So no command keeps or loads them by default:
the user opts in with ``--compile-cache`` (which sets :data:`COMPILE_CACHE_ENV` for the command and
its child processes) or by setting ``JAXPNE_COMPILE_CACHE=1``. Without it, a search that reaches
the JAX engine compiles in its own process (5-7 s on 2 CPU cores for the robust loops,
docs/performance.md), which only trees past ``auto_numpy_nodes`` pay on CPU.

The opt-in is read by the engine itself, just before it compiles for the first time
(:func:`apply_requested`), so no caller has to turn the cache on and asking for it does not import
JAX (a run that ends up on the reference engine never pays for that import). A script that wants
another folder calls :func:`enable_compilation_cache` with it.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

from jaxpne.core import caches

_requested: str | None = None  # the cache folder asked for, None until a caller opts in
_applied: str | None = None  # the folder jax.config points at, once set


COMPILE_CACHE_ENV = "JAXPNE_COMPILE_CACHE"  # "1": keep compiled searches (what --compile-cache sets)


def compile_cache_opted_in() -> bool:
    """Whether the user asked for compiled searches to be kept (``JAXPNE_COMPILE_CACHE`` set to
    anything but ``""`` / ``0``)."""
    return os.environ.get(COMPILE_CACHE_ENV, "") not in ("", "0")


def default_cache_dir() -> str | None:
    """``jax`` in the project's cache folder (:func:`jaxpne.core.caches.cache_folder`); ``None``
    unless the user opted in (:func:`compile_cache_opted_in`) or when caches are off (``--no-cache``)."""
    folder = caches.cache_folder("jax") if compile_cache_opted_in() else None
    return None if folder is None else str(folder)


def enable_compilation_cache(path: str | None = None) -> str | None:
    """Turn on the persistent compilation cache in ``path`` (default :func:`default_cache_dir`: only
    where the user opted in).

    Returns the folder (``None``: no opt-in or caches off, nothing is stored). Compiled searches are then
    stored there and loaded by later processes (measured in docs/performance.md: a cold compile of
    the search loop takes about a second). Unlike the project's other caches these entries are
    compiled code (XLA executables, JAX's own format), so the folder is made readable and writable
    by the user alone.
    """
    global _requested
    requested = path or default_cache_dir()
    if requested is None:
        return None
    _requested = requested
    if "jax" in sys.modules:
        apply_requested()
    return _requested


# XLA:CPU runs a while loop that accesses fewer bytes than this as one compiled kernel, provided its
# body holds no scatter, sort, custom call or library ("custom") fusion (its small-while-loop hoisting
# pass); any other loop runs op by op through its runtime (~0.5-1 us of dispatch per op, ~300 ops per
# expansion). The search loop's carry is the whole tree, so without this option every expansion pays
# that dispatch. The search loop keeps its body free of those ops (expansion.nth_true,
# selection.max_float32; tested in tests/test_compile_options.py), and as one kernel an expansion
# costs ~30-40 us against ~150 us when only its inner loops were (10^5 nodes, bearing b = 8;
# docs/performance.md, "Cost per expansion").
WHOLE_LOOP_OPTION = "xla_cpu_small_while_loop_byte_threshold"
WHOLE_LOOP_BYTES = 1_000_000_000
WHOLE_LOOP_FLAG = f"--xla_backend_extra_options={WHOLE_LOOP_OPTION}={WHOLE_LOOP_BYTES}"


def enable_whole_loop_kernels() -> bool:
    """Opt in to XLA:CPU compiling each search loop as one kernel (``WHOLE_LOOP_FLAG`` added to
    ``XLA_FLAGS``); the engine's package calls it on import (:mod:`jaxpne.search.jax`). XLA reads its
    flags once, when JAX first creates its CPU client, so this works before the process's first JAX
    computation; afterwards it changes nothing and returns False. Not applied
    where the user's ``XLA_FLAGS`` already pass backend options, or with an accelerator installed
    (the option is XLA:CPU's). Results are unchanged: the same operations, compiled together."""
    from jaxpne.search.config import accelerator_installed

    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_backend_extra_options" in flags or accelerator_installed():
        return False
    backends = sys.modules.get("jax._src.xla_bridge")
    if backends is not None and backends.backends_are_initialized():
        return False  # the CPU client exists already
    os.environ["XLA_FLAGS"] = f"{flags} {WHOLE_LOOP_FLAG}".strip()
    return True


def whole_loop_kernels_requested() -> bool:
    """Whether this process's ``XLA_FLAGS`` ask XLA:CPU for whole-loop kernels (``WHOLE_LOOP_OPTION`` at
    ``WHOLE_LOOP_BYTES`` or more, as :func:`enable_whole_loop_kernels` sets it, or the user's own).
    Only XLA:CPU reads the option; a loop whose body holds an op that XLA:CPU cannot compile into it
    (a scatter, a sort, a library call) still runs op by op."""
    found = re.search(rf"{WHOLE_LOOP_OPTION}=(\d+)", os.environ.get("XLA_FLAGS", ""))
    return found is not None and int(found.group(1)) >= WHOLE_LOOP_BYTES


SEARCH_LOOP = 'op_name="jit(search_batch)/while/body/closed_call/while"'  # the loop inside the lanes' map


def search_loops_as_one_kernel(hlo_text: str) -> tuple[int, int]:
    """``(loops, as_one_kernel)``: the search loops in a compiled ``search_batch`` (its optimized HLO,
    ``compiled.as_text()``) and how many of them XLA:CPU compiled into one kernel (the loop moved into
    a call marked ``xla_cpu_small_call``); the others run op by op."""
    lines = hlo_text.splitlines()
    loops = sum(1 for line in lines if " while(" in line and SEARCH_LOOP in line)
    whole = sum(1 for line in lines if " call(" in line and SEARCH_LOOP in line and "xla_cpu_small_call" in line)
    return loops, whole


def apply_requested() -> None:
    """Point ``jax.config`` at the requested folder: the one a caller gave
    :func:`enable_compilation_cache`, else :func:`default_cache_dir` (no-op without an opt-in or when
    done)."""
    global _applied
    requested = _requested or default_cache_dir()
    if requested is None or _applied == requested:
        return
    import jax

    if not caches.make_private_folder(Path(requested)):
        return  # no writable folder: compile as without the cache
    jax.config.update("jax_compilation_cache_dir", requested)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    _applied = requested
