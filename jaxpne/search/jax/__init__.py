"""The JAX engine: the pure kernel (one ``lax.while_loop`` over the fixed-size tree) and its host side (shape buckets, packing, compiled-function cache, results).

Importing the engine chooses how XLA:CPU compiles its loops: each search loop as one kernel
(:func:`compile_cache.enable_whole_loop_kernels`, 3-5x cheaper per expansion, docs/performance.md),
provided JAX's CPU client does not exist yet, the user's ``XLA_FLAGS`` pass no backend options of
their own and no accelerator is installed. The choice is made here, once, so that every caller (the
command line, a script, a test, a notebook) runs the same loops without setting flags itself; where it
cannot be made (JAX already started), the engine runs its op-by-op loops (:func:`host.default_walk_from`),
with the same results.
"""

from jaxpne.search.jax import compile_cache as _compile_cache

_compile_cache.enable_whole_loop_kernels()
