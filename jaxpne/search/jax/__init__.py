"""The JAX engine: the pure kernel (one ``lax.while_loop`` over the fixed-size tree) and its host side (shape buckets, packing, compiled-function cache, results)."""
