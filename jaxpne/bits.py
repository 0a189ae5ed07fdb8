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


class RowSets:
    """Sets of atom indices, one per row, in compressed-row form: row ``r`` is
    ``indices[starts[r]:starts[r + 1]]``. What grounding produces: its size follows the number of
    atoms the rows name, not ``rows x words`` as the packed matrix does (10^5 actions over 2 * 10^5
    atoms are 10^5 indices here, 10 GB of ``uint32[A, W]`` words)."""

    def __init__(self, starts: np.ndarray, indices: np.ndarray, words: int):
        self.starts = np.asarray(starts, dtype=np.int64)
        self.indices = np.asarray(indices, dtype=np.int64)
        self.words = words
        self._row_ids = None
        if self.starts.ndim != 1 or len(self.starts) < 1 or self.starts[0] != 0 or self.starts[-1] != len(self.indices):
            raise ValueError("RowSets: starts must run from 0 to len(indices)")
        if len(self.indices) and (self.indices.min() < 0 or self.indices.max() >= words * WORD_BITS):
            raise ValueError(f"RowSets: an atom index outside {words} words")

    @property
    def num_rows(self) -> int:
        return len(self.starts) - 1

    def row(self, r: int) -> np.ndarray:
        return self.indices[self.starts[r]:self.starts[r + 1]]

    def row_ids(self) -> np.ndarray:
        """``int64[len(indices)]``: the row of every index (computed once)."""
        if self._row_ids is None:
            self._row_ids = np.repeat(np.arange(self.num_rows), np.diff(self.starts))
        return self._row_ids

    def dense(self) -> np.ndarray:
        """``uint32[rows, words]``, bit for bit :func:`pack_rows` of the rows (a repeated index sets
        its bit once)."""
        out = np.zeros((self.num_rows, self.words), dtype=np.uint32)
        if len(self.indices):
            flat = self.row_ids() * self.words + self.indices // WORD_BITS
            bit = np.left_shift(np.uint32(1), (self.indices % WORD_BITS).astype(np.uint32))
            order = np.argsort(flat, kind="stable")
            flat, bit = flat[order], bit[order]
            first = np.flatnonzero(np.r_[True, flat[1:] != flat[:-1]])
            out.reshape(-1)[flat[first]] = np.bitwise_or.reduceat(bit, first)
        return out

    @classmethod
    def from_dense(cls, matrix: np.ndarray) -> "RowSets":
        rows, words = matrix.shape
        flags = np.unpackbits(np.ascontiguousarray(matrix, dtype=np.uint32).view(np.uint8).reshape(rows, 4 * words),
                              axis=1, bitorder="little")
        r, i = np.nonzero(flags)
        return cls(np.r_[0, np.cumsum(np.bincount(r, minlength=rows))], i, words)

    @classmethod
    def from_lists(cls, rows: list[list[int]], words: int) -> "RowSets":
        lengths = np.fromiter((len(r) for r in rows), dtype=np.int64, count=len(rows))
        indices = np.fromiter((i for r in rows for i in r), dtype=np.int64, count=int(lengths.sum()))
        return cls(np.r_[0, np.cumsum(lengths)], indices, words)
