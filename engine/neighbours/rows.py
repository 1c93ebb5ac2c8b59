"""Rows completed from half rows: transposes and merges into full, ascending rows; rows appended to.

Every pair is in exactly one of its two half rows (``gather_half``); the pair test is symmetric,
so the full list is the half list merged with its transpose (``complete_rows``), and a particle
appended with its own row goes into its neighbours' rows (``append_reverse``).
"""
from __future__ import annotations

import numba
from numba import njit, prange

from lmcb.engine.jitopts import PRANGE


@njit(cache=True, **PRANGE)
def transpose_pairs(src, nsrc, n, dst, ndst, parts):
    """``dst[i]`` = the j whose row ``src[j]`` holds i, ascending; returns the largest full row.

    Walking j in order appends to every row in ascending order: one pass over the pairs sorts
    all rows (3-6 ns per pair measured, against ~30 for an insertion sort of the rows). Each
    of ``parts`` threads walks every j but writes only the rows of its share of i, so no two
    threads write one row. A row that would overflow ``dst`` is counted, not written: the
    caller grows the list and retries. "Full row" is |dst[i]| + |src[i]|.
    """
    cap = dst.shape[1]
    largest = 0
    for part in prange(parts):
        lo = part * n // parts
        hi = (part + 1) * n // parts
        for i in range(lo, hi):
            ndst[i] = 0
        for j in range(n):
            for k in range(nsrc[j]):
                i = src[j, k]
                if lo <= i < hi:
                    if ndst[i] < cap:
                        dst[i, ndst[i]] = j
                    ndst[i] += 1
        biggest = 0
        for i in range(lo, hi):
            biggest = max(biggest, ndst[i] + nsrc[i])
        largest = max(largest, biggest)
    return largest


@njit(cache=True, **PRANGE)
def merge_rows(a, na, b, nb, n):
    """a[i] <- the ascending merge of a[i, :na[i]] and b[i, :nb[i]] (both ascending), in place."""
    for i in prange(n):
        p = na[i] - 1
        q = nb[i] - 1
        w = na[i] + nb[i] - 1
        while q >= 0:
            if p >= 0 and a[i, p] > b[i, q]:
                a[i, w] = a[i, p]
                p -= 1
            else:
                a[i, w] = b[i, q]
                q -= 1
            w -= 1
        na[i] = na[i] + nb[i]


def complete_rows(half, nhalf, n, out, nout):
    """The full list in ``out``, rows ascending, from ``gather_half``'s (``half`` is overwritten).

    out = transpose(half): for each i, the partners that found it, ascending; transposing that
    back gives each half row sorted; merging the two gives row i. Two passes over half the
    pairs, against a sort of every row. Returns False, writing nothing useful, when a row
    would not fit the stride.
    """
    parts = numba.get_num_threads()
    if transpose_pairs(half, nhalf, n, out, nout, parts) > out.shape[1]:
        return False
    transpose_pairs(out, nout, n, half, nhalf, parts)
    merge_rows(out, nout, half, nhalf, n)
    return True


@njit(cache=True)
def append_reverse(nbr, nnb, first, n):
    """Each particle j >= first into the rows of its neighbours i < first, given j's own rows.

    The pair test is symmetric, so i holds j exactly when j holds i; taking j ascending keeps the
    rows ascending. Returns False when a row would reach its last slot (the compaction's scratch).
    """
    cap = nbr.shape[1] - 1
    for j in range(first, n):
        for a in range(nnb[j]):
            i = nbr[j, a]
            if i >= first:
                break
            if nnb[i] >= cap:
                return False
            nbr[i, nnb[i]] = j
            nnb[i] += 1
    return True
