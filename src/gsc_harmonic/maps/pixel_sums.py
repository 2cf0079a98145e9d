"""Compiled (numba) per-pixel sums and stream statistics: what ``numpy.bincount`` and four reductions did.

``numpy.bincount`` checks its bins' range and allocates its result on every call, one stream at a time
(3.6 ns per sample with weights, 2.0 without, on the project's 2-core machine, 2.8e6 samples, nside
128); here all of a detector's streams and its hits take one pass.  The sums are made in the same
order (sample after sample, from zero), so they are bincount's bits.  The kernels release the GIL, so
detectors binned on threads run in parallel.
"""
from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["add_streams_at_pixels", "fold_with_stats", "stats_update", "value_stats"]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _add_streams(bins, streams, sums, hits) -> int:
    npix = hits.shape[0]
    n = bins.shape[0]
    ns = len(streams)
    acc = np.empty(ns)  # the open run's sums: sums[:, p] plus the run's values so far, in sample order
    h = 0
    p = -1  # the open run's pixel (-1: none yet)
    for i in range(n):  # one flat loop: blocked, the run's sums no longer stay in registers (2.1 -> 3.9 ns)
        q = bins[i]
        if q != p or q < 0:
            if p >= 0:  # close the run: its sums and hits back to the maps
                for r in range(ns):
                    sums[r, p] = acc[r]
                hits[p] = h
            if q < 0 or q >= npix:
                return i
            p = q
            for r in range(ns):
                acc[r] = sums[r, p]
            h = hits[p]
        h += 1
        for r in range(ns):
            acc[r] += streams[r][i]
    if p >= 0:
        for r in range(ns):
            sums[r, p] = acc[r]
        hits[p] = h
    return -1


def _refuse(bins: NDArray, bad: int, npix: int) -> None:
    if bad >= 0:
        raise ValueError(f"pixel index {int(bins[bad])} at sample {bad} is outside [0, {npix})")


def add_streams_at_pixels(bins: NDArray[np.integer], streams, sums: NDArray[np.float64],
                          hits: NDArray[np.int64]) -> None:
    """sums[r, bins[i]] += streams[r][i] for every stream r and sample i, and hits[bins[i]] += 1, in one pass.

    Row r is ``numpy.bincount(bins, streams[r])``, bit for bit (the same additions in the same order,
    from zero), when ``sums`` and ``hits`` start at zero.  One pass, not one per stream, and each run
    of samples in one pixel is summed in registers: the run's first addition is to the pixel's sum
    so far, and the run's total is stored when the pixel changes, so the additions (and their bits)
    are bincount's, but none waits for the previous one's store (a scan's neighbouring samples share
    a pixel; ``validate/benchmark_pixel_sums.py`` times it against a read-modify-write per sample).
    ``streams``: a sequence of (n,) arrays, summed in float64 (made contiguous, and cast to float64
    unless they share a dtype, only where they are not already).

    Raises ValueError, naming the sample, for a bin outside [0, len(hits)) (the sums and hits then
    hold the samples before it), and, before any addition, for arrays whose shapes do not match
    (``sums`` (len(streams), len(hits)), every stream as long as ``bins``): the compiled pass does
    not check its indices.
    """
    streams = [np.asarray(v) for v in streams]
    n = np.shape(bins)[0]
    if np.ndim(bins) != 1 or np.ndim(hits) != 1 or any(v.shape != (n,) for v in streams):
        raise ValueError(f"add_streams_at_pixels: bins {np.shape(bins)}, hits {np.shape(hits)} and every stream "
                         f"{[v.shape for v in streams]} must be 1-D, the streams as long as bins")
    if streams and np.shape(sums) != (len(streams), hits.shape[0]):
        raise ValueError(f"add_streams_at_pixels: sums has shape {np.shape(sums)}, needs "
                         f"{(len(streams), hits.shape[0])} (streams, pixels of hits)")
    dtypes = {v.dtype for v in streams}
    dtype = dtypes.pop() if len(dtypes) == 1 else np.float64
    # one array type for all (dtype and layout): the kernel indexes them as one tuple; no copy when they are
    streams = tuple(np.ascontiguousarray(v, dtype=dtype) for v in streams)
    if not streams:  # the hits alone: one stream of zeros, summed into a scratch row
        streams, sums = (np.zeros(np.shape(bins)[0]),), np.zeros((1, hits.shape[0]))
    _refuse(bins, _add_streams(bins, streams, sums, hits), hits.shape[0])


@numba.njit(cache=True, inline="always", error_model="numpy")
def stats_update(n, g, st) -> None:
    """st (4,) = min, max, sum, sum of squares updated with g[:n], in four interleaved partial sums.

    The partial sums (samples k = 0, 1, 2, 3 mod 4, added pairwise at the end) break the chains of
    dependent additions, so the loop runs at the adders' throughput; the order is fixed, the bits too.
    """
    lo0 = lo1 = lo2 = lo3 = st[0]
    hi0 = hi1 = hi2 = hi3 = st[1]
    s0 = s1 = s2 = s3 = 0.0
    q0 = q1 = q2 = q3 = 0.0
    m = n - n % 4
    for k in range(0, m, 4):
        a0, a1, a2, a3 = g[k], g[k + 1], g[k + 2], g[k + 3]
        lo0, lo1, lo2, lo3 = min(lo0, a0), min(lo1, a1), min(lo2, a2), min(lo3, a3)
        hi0, hi1, hi2, hi3 = max(hi0, a0), max(hi1, a1), max(hi2, a2), max(hi3, a3)
        s0, s1, s2, s3 = s0 + a0, s1 + a1, s2 + a2, s3 + a3
        q0, q1, q2, q3 = q0 + a0 * a0, q1 + a1 * a1, q2 + a2 * a2, q3 + a3 * a3
    for k in range(m, n):
        a0 = g[k]
        lo0, hi0, s0, q0 = min(lo0, a0), max(hi0, a0), s0 + a0, q0 + a0 * a0
    st[0] = min(min(lo0, lo1), min(lo2, lo3))
    st[1] = max(max(hi0, hi1), max(hi2, hi3))
    st[2] += (s0 + s1) + (s2 + s3)
    st[3] += (q0 + q1) + (q2 + q3)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _stats(g, st) -> None:
    st[0], st[1], st[2], st[3] = np.inf, -np.inf, 0.0, 0.0
    stats_update(g.shape[0], g, st)
    if st[2] != st[2]:  # a NaN (or +inf and -inf) in g: min and max, which skip NaN, say so too
        st[0] = st[1] = np.nan


def value_stats(g: NDArray[np.float64]) -> NDArray[np.float64]:
    """(min, max, sum, sum of squares) of a stream in one pass (:func:`stats_update`): a fixed order, so
    fixed bits (not numpy's pairwise sums').  A NaN in ``g`` makes every entry NaN, as in numpy."""
    st = np.empty(4)
    _stats(g, st)
    return st


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _fold_stats(g3, out, st) -> None:
    """out[p] = sum over s of g3[p, s] (from g3[p, 0], in spin order); st = (min, max, sum, sum of squares) of g3."""
    n_per, n_spin, m = g3.shape
    st[0], st[1], st[2], st[3] = np.inf, -np.inf, 0.0, 0.0
    for p in range(n_per):
        o = out[p]
        for s in range(n_spin):
            r = g3[p, s]
            if s == 0:
                for k in range(m):
                    o[k] = r[k]
            else:
                for k in range(m):
                    o[k] += r[k]
            stats_update(m, r, st)  # the spin just read, from the first level of cache
    if st[2] != st[2]:  # a NaN (or +inf and -inf) in g3: min and max, which skip NaN, say so too
        st[0] = st[1] = np.nan


def fold_with_stats(g: NDArray[np.float64], fold: tuple[int, int, int]
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A stream's spins summed, and its (min, max, sum, sum of squares), in one pass over it.

    Parameters
    ----------
    g : ndarray of float64, shape (n_periods * spins * m,)
        The stream, period after period, spin after spin (K).
    fold : (n_periods, spins, m)

    Returns
    -------
    folded : ndarray of float64, shape (n_periods * m,)
        ``g.reshape(fold).sum(1).ravel()`` bit for bit (numpy adds the spins in order, from the first).
    stats : ndarray of float64, shape (4,)
        (min, max, sum, sum of squares) of ``g`` (K, K, K, K²): each spin's :func:`stats_update`
        (four partial sums), added to the running sums spin after spin (a fixed order, so fixed bits,
        though not :func:`value_stats`' over the whole stream).  A NaN in ``g`` makes every entry NaN.

    One pass over the stream, not a fold and then the statistics: each spin is added to the fold and
    then, while still in the first level of cache, to the statistics, so the stream (just written by
    the interpolation) is read from memory once instead of twice.
    """
    g = np.ascontiguousarray(g, dtype=np.float64)
    n_per, n_spin, m = (int(v) for v in fold)
    if g.shape != (n_per * n_spin * m,) or n_spin < 1:
        raise ValueError(f"fold_with_stats: a stream of shape {g.shape} does not fold as {tuple(fold)}")
    out = np.empty((n_per, m))
    st = np.empty(4)
    _fold_stats(g.reshape(n_per, n_spin, m), out, st)
    return out.ravel(), st
