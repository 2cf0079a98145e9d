"""Polarized binned maps: I, Q, U per pixel from the 3 x 3 normal equations.

A detector whose pointing has polarization angle psi (radians; the ducc0 psi of
``docs/conventions.md`` #8, which already includes the detector's psi_pol, #15)
sees, for a perfect co-polar beam, ``d = T + Q cos 2psi + U sin 2psi``
(HEALPix COSMO convention, ``docs/conventions.md``).  For the samples k falling in
a pixel, with ``a_k = (1, cos 2psi_k, sin 2psi_k)``, the binned (white-noise,
uniform-weight) estimate solves

    (sum_k a_k a_k^T) (I, Q, U)^T = sum_k d_k a_k,

a symmetric 3 x 3 system per pixel.  :func:`bin_pol_streams` accumulates its
six independent matrix entries and the right-hand sides of several streams that
share the pixels and angles (the beam regions), chunk by chunk like
:func:`gsc_harmonic.maps.binning.bin_streams`; :func:`solve_iqu` solves where the
matrix is well conditioned and writes ``healpy.UNSEEN`` in I, Q and U elsewhere.

Conditioning
------------
``rcond`` is the reciprocal 2-norm condition number of the pixel's matrix,
lambda_min / lambda_max of its eigenvalues (``1 / numpy.linalg.cond``); 0 where
the pixel is unobserved.  Since ``|a_k|^2 = 2``, the matrix has trace 2 N and
``lambda_max >= N`` (N = hits), ``lambda_min <= N / 2``: rcond <= 1/2, reached when
the angles 2psi are spread uniformly.  A pixel is solved iff
``rcond >= rcond_threshold`` (default :data:`POL_RCOND_THRESHOLD` = 1e-3).  Rank 3
needs at least three angles distinct modulo pi, so a solved pixel always has
hits >= 3; a pixel seen at one or two angles (however many times) has rcond ~ 1e-16
or exactly 0 and is UNSEEN.  Why 1e-3: a per-sample error bounded by eps (an
interpolation error, noise) changes the solution by at most
``eps / sqrt(rcond)`` in the 2-norm of (I, Q, U) (||M^-1 A^T|| = lambda_min^-1/2
and lambda_min = rcond lambda_max >= rcond N), so 1e-3 bounds the amplification
to ~32 (1.4 for ideal coverage) and keeps only pixels whose Q and U are
meaningfully constrained.  Map-makers in the field use the same cut:
TOAST's ``FilterBin.rcond_threshold`` defaults to 1e-3; its ``MapMaker``
(``map_rcond_threshold``, 1e-8), litebird_sim (condition number <= 1e10) and
SPT-3G (condition number <= 1e12) use looser cuts that only reject numerically
singular pixels.  The threshold is a parameter everywhere.

This module imports nothing from the physics layers.
"""
from __future__ import annotations

import logging
from concurrent.futures import Executor
from typing import Any, Mapping, Sequence, Union, overload

import healpy as hp
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .binning import UNSEEN, _check_nside, _check_pixels, _check_values

logger = logging.getLogger(__name__)

__all__ = ["POL_RCOND_THRESHOLD", "ATA_ENTRIES", "bin_pol_streams", "cos_sin_2psi", "pixel_rcond", "solve_iqu",
           "RunningPolMaps", "coadd_iqu"]

#: default lower bound on a pixel's reciprocal condition number for I, Q, U to be solved
POL_RCOND_THRESHOLD = 1e-3
#: the six independent entries of A^T A, in the order of ``bin_pol_streams``' first axis
ATA_ENTRIES = ("II", "IQ", "IU", "QQ", "QU", "UU")
#: pixels solved per batch of numpy.linalg calls (bounds the temporaries' memory)
_BLOCK = 1 << 18
#: samples per block of :func:`bin_pol_streams`' sums (at least 4 npix: a block's bincounts also cost
#: O(npix)); 2**16 keeps a block's ~10 temporaries (512 KiB each) in a core's cache
SUM_BLOCK = 1 << 16
#: the blocks are dealt to this many lanes, each summed on its own and then added in lane order:
#: fixed, so that the sums' bits do not depend on the threads
SUM_LANES = 2


def bin_pol_streams(
    pixels: NDArray[np.int64], psi: NDArray[np.float64], streams: Sequence[NDArray[np.float64]],
    npix: int, *, weight: int = 1, fold: tuple[int, int, int] | None = None, repeat: int = 1,
    workers: Executor | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Per-pixel normal equations of I, Q, U for several streams, and the hits.

    Inputs are trusted (see :func:`coadd_iqu` for a checked call).

    Parameters
    ----------
    pixels : ndarray of int64, shape (n,)
        RING pixel of each sample.
    psi : ndarray of float64, shape (n,)
        Polarization angle of each sample, radians (the pointing's psi,
        detector psi_pol included; ``docs/conventions.md`` #8, #15).
    streams : sequence of ndarray of float64, each shape (n,)
        Sample values, K, all seen at ``pixels`` and ``psi`` (e.g. one per region).
    npix : int
        Number of pixels of the maps, 12 nside**2.
    weight : int, optional
        Every sample counts ``weight`` times (a ring sample standing for
        ``weight`` spins).
    fold : (n_periods, spins, m), optional
        Pixels and psi repeat every spin: ``pixels``, ``psi`` and each stream
        hold n_periods * spins * m samples, and the pixels and angles of the
        first spin of each period are used for all of its spins (the streams'
        spins are summed first), as in ``bin_streams``.
    repeat : int, optional
        Each sample stands for ``repeat`` samples at its pixel and angle whose
        values are already summed into it (a caller that folded the spins
        itself, :func:`gsc_harmonic.maps.binning.spin_sum`): the matrix and the
        hits count ``repeat`` per sample, as ``bin_streams``' ``repeat``.
        Ignored with ``fold``.
    workers : concurrent.futures.Executor, optional
        Sum the :data:`SUM_LANES` lanes of blocks as parallel tasks (numpy's
        ``tan`` and ``bincount`` release the GIL); the lanes and blocks do not
        depend on the threads, nor do the bits.

    Notes
    -----
    cos 2psi and sin 2psi come from :func:`cos_sin_2psi`.  With at least
    2 :data:`SUM_LANES` blocks of :data:`SUM_BLOCK` samples (or 4 npix, as a
    block's bincounts also cost O(npix)), the blocks are summed in cache, lane
    by lane: on the project's 2-core machine ~36 ns per sample for three streams
    with two workers, against ~75-85 ns for whole-array sums with ``numpy.cos``
    and ``numpy.sin``.  With fewer (high nside, few samples per pixel) every row
    is one whole-array ``bincount``, one task per row.  Which of the two depends
    on the number of samples and npix only, never on the threads.

    Returns
    -------
    ata : ndarray of float64, shape (6, npix)
        Entries of sum a a^T, a = (1, cos 2psi, sin 2psi), in the order
        :data:`ATA_ENTRIES` (sum 1, sum c, sum s, sum c^2, sum c s, sum s^2),
        counted ``weight`` (x ``spins``) times per sample; dimensionless.
    atd : ndarray of float64, shape (len(streams), 3, npix)
        sum d, sum d c, sum d s per stream and pixel, K.
    hits : ndarray of int64, shape (npix,)
        Number of samples per pixel, times ``weight`` (and ``spins``).
    """
    if fold is None:
        bins, ang, values = pixels, psi, list(streams)
    else:
        bins, ang = pixels.reshape(fold)[:, 0, :].ravel(), psi.reshape(fold)[:, 0, :].ravel()
        values = [v.reshape(fold).sum(1).ravel() for v in streams]
    scale = weight * (int(repeat) if fold is None else fold[1])
    n = bins.shape[0]
    block = max(SUM_BLOCK, 4 * int(npix))
    blocks = [(lo, min(lo + block, n)) for lo in range(0, n, block)]
    if len(blocks) >= 2 * SUM_LANES:  # many samples per pixel: blocks in cache, dealt to the lanes
        lanes = [blocks[k::SUM_LANES] for k in range(SUM_LANES)]
        if workers is None:
            parts = [_lane_sums(bins, ang, values, npix, lane) for lane in lanes]
        else:
            parts = [f.result() for f in [workers.submit(_lane_sums, bins, ang, values, npix, lane)
                                          for lane in lanes]]
        acc = parts[0]
        for part in parts[1:]:  # in lane order: the same bits with or without workers
            acc += part
    else:  # few samples per pixel (high nside): whole-array sums, one task per row
        acc = _row_sums(bins, ang, values, npix, workers)
    hits = acc[0].astype(np.int64)
    if scale != 1:
        hits *= scale
    ata = acc[:6]
    ata[0] = hits
    if scale != 1:
        ata[1:] *= scale
    atd = acc[6:].reshape(len(values), 3, npix)
    if weight != 1:
        atd *= weight
    return ata, atd, hits


def cos_sin_2psi(psi: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """cos 2psi and sin 2psi (psi in radians) from t = tan psi: (1 - t^2) / (1 + t^2), 2 t / (1 + t^2).

    The same numbers as ``numpy.cos(2 psi)``, ``numpy.sin(2 psi)`` to a few 1e-16
    (absolute; ``tests/test_pol_binning.py``), at a fraction of the cost: numpy's
    ``tan`` is vectorized where its float64 ``cos`` and ``sin`` are not (on this
    project's machines about 1.6 against 15 ns per sample each).  No float equals
    an odd multiple of pi / 2, so t is always finite.
    """
    t = np.tan(psi)
    r = np.multiply(t, t)
    c = np.subtract(1.0, r)
    r += 1.0
    np.divide(1.0, r, out=r)
    c *= r
    r *= t
    r *= 2.0
    return c, r


def _row_sums(bins: NDArray[np.int64], ang: NDArray[np.float64], values: Sequence[NDArray[np.float64]],
              npix: int, workers: Executor | None) -> NDArray[np.float64]:
    """The rows of :func:`_lane_sums` over all samples at once, each row one ``bincount`` (a task with ``workers``)."""
    c, s = cos_sin_2psi(ang)
    acc = np.empty((6 + 3 * len(values), npix))
    weights = [lambda: None, lambda: c, lambda: s, lambda: c * c, lambda: c * s, lambda: s * s]
    for v in values:
        weights += [lambda v=v: v, lambda v=v: v * c, lambda v=v: v * s]

    def row(i: int) -> None:
        acc[i] = np.bincount(bins, weights=weights[i](), minlength=npix)

    rows = range(len(weights))
    if workers is None:
        for i in rows:
            row(i)
    else:
        for fut in [workers.submit(row, i) for i in rows]:
            fut.result()
    return acc


def _lane_sums(bins: NDArray[np.int64], ang: NDArray[np.float64], values: Sequence[NDArray[np.float64]],
               npix: int, blocks: Sequence[tuple[int, int]]) -> NDArray[np.float64]:
    """Unscaled sums over ``blocks`` (sample ranges): (6 + 3 len(values), npix).

    Rows: hits, sum c, s, c^2, c s, s^2 (c, s = cos 2psi, sin 2psi), then per stream
    sum d, d c, d s.  Block by block, so that the block's temporaries stay in cache;
    each block's per-pixel sums are added in block order.
    """
    acc = np.zeros((6 + 3 * len(values), npix))
    for lo, hi in blocks:
        b = bins[lo:hi]
        c, s = cos_sin_2psi(ang[lo:hi])
        acc[0] += np.bincount(b, minlength=npix)
        for row, w in ((1, c), (2, s), (3, c * c), (4, c * s), (5, s * s)):
            acc[row] += np.bincount(b, weights=w, minlength=npix)
        for j, v in enumerate(values):
            d = v[lo:hi]
            acc[6 + 3 * j] += np.bincount(b, weights=d, minlength=npix)
            acc[7 + 3 * j] += np.bincount(b, weights=d * c, minlength=npix)
            acc[8 + 3 * j] += np.bincount(b, weights=d * s, minlength=npix)
    return acc


def _matrices(ata: NDArray[np.float64]) -> NDArray[np.float64]:
    """(6, m) entries -> (m, 3, 3) symmetric matrices."""
    ii, iq, iu, qq, qu, uu = ata
    return np.stack([np.stack([ii, iq, iu], -1), np.stack([iq, qq, qu], -1),
                     np.stack([iu, qu, uu], -1)], -2)


def pixel_rcond(ata: NDArray[np.float64]) -> NDArray[np.float64]:
    """Reciprocal condition number of each pixel's 3 x 3 matrix.

    Parameters
    ----------
    ata : ndarray of float64, shape (6, npix)
        Matrix entries from :func:`bin_pol_streams` (summed over chunks as needed).

    Returns
    -------
    ndarray of float64, shape (npix,)
        lambda_min / lambda_max (``1 / numpy.linalg.cond``), in [0, 1/2];
        0 where the pixel is unobserved (``ata[0] == 0``) or singular.
    """
    npix = ata.shape[1]
    out = np.zeros(npix)
    seen = np.flatnonzero(ata[0] > 0)
    for start in range(0, seen.size, _BLOCK):
        idx = seen[start:start + _BLOCK]
        lam = np.linalg.eigvalsh(_matrices(ata[:, idx]))
        out[idx] = np.maximum(lam[:, 0], 0.0) / lam[:, 2]
    return out


def _check_threshold(rcond_threshold: float) -> float:
    t = float(rcond_threshold)
    if not (np.isfinite(t) and 0.0 < t <= 0.5):
        raise ValueError(f"rcond_threshold must lie in (0, 0.5] (rcond <= 1/2 always), got {rcond_threshold!r}")
    return t


def solve_iqu(
    ata: NDArray[np.float64], atd: NDArray[np.float64], *,
    rcond_threshold: float = POL_RCOND_THRESHOLD,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """I, Q, U per pixel and stream where the normal equations are well conditioned.

    Parameters
    ----------
    ata : ndarray of float64, shape (6, npix)
        Matrix entries from :func:`bin_pol_streams` (summed over chunks).
    atd : ndarray of float64, shape (n_streams, 3, npix)
        Right-hand sides from :func:`bin_pol_streams` (summed alike), K.
    rcond_threshold : float, optional
        A pixel is solved iff its reciprocal condition number is at least
        this, in (0, 1/2]; default :data:`POL_RCOND_THRESHOLD` (module
        docstring: why 1e-3).

    Returns
    -------
    iqu : ndarray of float64, shape (n_streams, 3, npix)
        I, Q, U maps per stream, K (COSMO convention); ``healpy.UNSEEN`` in all
        three where ``rcond < rcond_threshold`` (unobserved or too few angles).
    rcond : ndarray of float64, shape (npix,)
        Reciprocal condition number per pixel (:func:`pixel_rcond`).

    Raises
    ------
    ValueError
        If ``rcond_threshold`` is outside (0, 0.5] or the shapes disagree.
    """
    t = _check_threshold(rcond_threshold)
    if ata.ndim != 2 or ata.shape[0] != 6 or atd.ndim != 3 or atd.shape[1:] != (3, ata.shape[1]):
        raise ValueError(f"ata must have shape (6, npix) and atd (n_streams, 3, npix), "
                         f"got {ata.shape} and {atd.shape}")
    rcond = pixel_rcond(ata)
    iqu = np.full(atd.shape, UNSEEN)
    good = np.flatnonzero(rcond >= t)
    for start in range(0, good.size, _BLOCK):
        idx = good[start:start + _BLOCK]
        rhs = atd[:, :, idx].transpose(2, 1, 0)                       # (m, 3, n_streams)
        iqu[:, :, idx] = np.linalg.solve(_matrices(ata[:, idx]), rhs).transpose(2, 1, 0)
    return iqu, rcond


class RunningPolMaps:
    """I, Q, U maps of named streams, accumulated chunk by chunk.

    The polarized counterpart of :class:`gsc_harmonic.maps.binning.RunningMaps`.

    Parameters
    ----------
    names : sequence of str
        The streams, in order.
    nside : int
        HEALPix nside of the maps (RING).
    rcond_threshold : float, optional
        See :func:`solve_iqu`.
    """

    def __init__(self, names: Sequence[str], nside: int, *,
                 rcond_threshold: float = POL_RCOND_THRESHOLD) -> None:
        self.names = list(names)
        self.nside = _check_nside(nside)
        self.rcond_threshold = _check_threshold(rcond_threshold)
        npix = hp.nside2npix(self.nside)
        self.ata = np.zeros((6, npix))
        self.atd = np.zeros((len(self.names), 3, npix))
        self.hits = np.zeros(npix, dtype=np.int64)

    def add(self, pixels: NDArray[np.int64], psi: NDArray[np.float64],
            streams: Mapping[str, NDArray[np.float64]], **kw: Any) -> None:
        """Bin one chunk: ``streams[name]`` seen at ``pixels``, ``psi`` (radians, raveled alike); see :func:`bin_pol_streams`."""
        ata, atd, hits = bin_pol_streams(pixels, psi, [streams[n] for n in self.names],
                                         self.hits.size, **kw)
        self.ata += ata
        self.atd += atd
        self.hits += hits

    def rcond(self) -> NDArray[np.float64]:
        """Reciprocal condition number per pixel (:func:`pixel_rcond`), in [0, 1/2]."""
        return pixel_rcond(self.ata)

    def maps(self) -> dict[str, NDArray[np.float64]]:
        """(I, Q, U) maps per stream, shape (3, npix), K, ``healpy.UNSEEN`` where not solved."""
        iqu, _ = solve_iqu(self.ata, self.atd, rcond_threshold=self.rcond_threshold)
        return dict(zip(self.names, iqu))


@overload
def coadd_iqu(pixels: ArrayLike, psi: ArrayLike, values: Mapping[str, ArrayLike], nside: int, *,
              rcond_threshold: float = ...
              ) -> tuple[dict[str, NDArray[np.float64]], NDArray[np.int64], NDArray[np.float64]]: ...
@overload
def coadd_iqu(pixels: ArrayLike, psi: ArrayLike, values: ArrayLike, nside: int, *,
              rcond_threshold: float = ...
              ) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]: ...


def coadd_iqu(
    pixels: ArrayLike, psi: ArrayLike, values: Union[ArrayLike, Mapping[str, ArrayLike]], nside: int, *,
    rcond_threshold: float = POL_RCOND_THRESHOLD,
) -> tuple[Union[NDArray[np.float64], dict[str, NDArray[np.float64]]], NDArray[np.int64], NDArray[np.float64]]:
    """Binned I, Q, U maps of samples ``d = T + Q cos 2psi + U sin 2psi`` (checked inputs).

    Parameters
    ----------
    pixels : array_like of int, any shape
        RING pixel of each sample at ``nside``.
    psi : array_like of float, same shape as ``pixels``
        Polarization angle of each sample, radians (``docs/conventions.md`` #8, #15).
    values : array_like or mapping of str to array_like
        Sample values (K), same shape as ``pixels``; or one such array per
        region, all seen with the same pixels and angles.
    nside : int
        HEALPix nside of the output maps.
    rcond_threshold : float, optional
        A pixel is solved iff its reciprocal condition number is at least this
        (:func:`solve_iqu`; default :data:`POL_RCOND_THRESHOLD` = 1e-3).

    Returns
    -------
    maps : ndarray of float64, shape (3, 12 nside**2), or dict of them
        I, Q, U, K; ``healpy.UNSEEN`` in all three where not solved.  A dict
        (same keys and order) when ``values`` is one.
    hits : ndarray of int64, shape (12 nside**2,)
        Number of samples per pixel.
    rcond : ndarray of float64, shape (12 nside**2,)
        Reciprocal condition number per pixel, in [0, 1/2] (0: unobserved).

    Raises
    ------
    ValueError
        If ``nside`` is not a power of 2, ``pixels`` is not integer, a pixel is
        outside [0, 12 nside**2), shapes differ, a value or angle is not
        finite, or ``rcond_threshold`` is outside (0, 0.5].
    """
    nside = _check_nside(nside)
    t = _check_threshold(rcond_threshold)
    npix = hp.nside2npix(nside)
    pix, flat = _check_pixels(pixels, npix, nside)
    ang = np.asarray(psi, dtype=np.float64)
    if ang.shape != pix.shape:
        raise ValueError(f"psi has shape {ang.shape}, pixels have {pix.shape}")
    if not np.all(np.isfinite(ang)):
        raise ValueError(f"psi contains {np.count_nonzero(~np.isfinite(ang))} non-finite angles")
    named = isinstance(values, Mapping)
    items = values if named else {"": values}
    streams = [_check_values(v, pix.shape, f"[{k!r}]" if named else "") for k, v in items.items()]
    ata, atd, hits = bin_pol_streams(flat, ang.ravel(), streams, npix)
    iqu, rcond = solve_iqu(ata, atd, rcond_threshold=t)
    result: Union[NDArray[np.float64], dict[str, NDArray[np.float64]]]
    result = dict(zip(items, iqu)) if named else iqu[0]
    logger.debug("binned %d samples into I, Q, U at %d of %d pixels (%d observed)", flat.size,
                 int(np.count_nonzero(rcond >= t)), npix, int(np.count_nonzero(hits)))
    return result, hits, rcond
