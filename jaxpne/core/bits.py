"""Bit-array helpers: a state over ``num_atoms`` atoms is ``uint32[W]`` with ``W = ceil(num_atoms / 32)``.

Atom ``i`` lives in word ``i // 32``, bit ``i % 32``. Unused high bits of the last word are always 0.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

WORD_BITS = 32


def num_words(num_atoms: int) -> int:
    """Words needed for ``num_atoms`` atoms (at least one, so that empty tasks still have a shape)."""
    return max(1, -(-num_atoms // WORD_BITS))


def pack(atom_indices: Iterable[int], words: int) -> np.ndarray:
    """Set of atom indices -> ``uint32[words]``."""
    out = np.zeros(words, dtype=np.uint32)
    for i in atom_indices:
        out[i // WORD_BITS] |= np.uint32(1) << np.uint32(i % WORD_BITS)
    return out


def pack_rows(rows: list[list[int]], words: int) -> np.ndarray:
    """One set of atom indices per row -> ``uint32[len(rows), words]`` (as :func:`pack` on each row,
    in one vectorized pass: grounding packs thousands of rows)."""
    lengths = np.fromiter((len(r) for r in rows), dtype=np.int64, count=len(rows))
    atoms = np.fromiter((i for r in rows for i in r), dtype=np.int64, count=int(lengths.sum()))
    out = np.zeros((len(rows), words), dtype=np.uint32)
    np.bitwise_or.at(out, (np.repeat(np.arange(len(rows)), lengths), atoms // WORD_BITS),
                     np.left_shift(np.uint32(1), (atoms % WORD_BITS).astype(np.uint32)))
    return out


def unpack(bits: np.ndarray) -> list[int]:
    """``uint32[W]`` -> sorted list of atom indices that are set."""
    bits = np.asarray(bits, dtype=np.uint32)
    flags = np.unpackbits(bits.view(np.uint8), bitorder="little")
    return np.flatnonzero(flags).tolist()


def contains(state: np.ndarray, subset: np.ndarray) -> np.ndarray:
    """Whether every bit of ``subset`` is set in ``state`` (broadcasts over leading axes)."""
    return np.all((state & subset) == subset, axis=-1)


def disjoint(state: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Whether no bit of ``other`` is set in ``state`` (broadcasts over leading axes)."""
    return np.all((state & other) == 0, axis=-1)
