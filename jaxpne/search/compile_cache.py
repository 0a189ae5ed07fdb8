"""JAX's persistent compilation cache, turned on only when a caller asks for it.

The library never changes ``jax.config`` by itself: the command line (or a script) calls
:func:`enable_compilation_cache` once. The request is applied at once if JAX is already imported,
otherwise just before the JAX engine compiles for the first time, so asking for the cache does not
import JAX (a run that ends up on the reference engine never pays for that import).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

_requested: str | None = None  # the cache folder asked for, None until a caller opts in
_applied: str | None = None  # the folder jax.config points at, once set


def default_cache_dir() -> str:
    """``$JAXPNE_CACHE_DIR``, else ``~/.cache/jaxpne/jax``."""
    return os.environ.get("JAXPNE_CACHE_DIR") or str(Path.home() / ".cache" / "jaxpne" / "jax")


def enable_compilation_cache(path: str | None = None) -> str:
    """Opt in to the persistent compilation cache in ``path`` (default :func:`default_cache_dir`).

    Returns the folder. Compiled searches are then stored there and loaded by later processes
    (measured in docs/performance.md: a cold compile of the search loop takes about a second).
    """
    global _requested
    _requested = path or default_cache_dir()
    if "jax" in sys.modules:
        apply_requested()
    return _requested


def apply_requested() -> None:
    """Point ``jax.config`` at the requested folder (no-op without a request or when done)."""
    global _applied
    if _requested is None or _applied == _requested:
        return
    import jax

    Path(_requested).mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", _requested)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    _applied = _requested
