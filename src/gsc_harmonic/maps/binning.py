"""Co-added maps from time-ordered data (paper Sect. 2.4): the one binner of the package.

The paper projects each sample onto the HEALPix pixel of its beam centre
(matrix N) and averages all samples falling in the same pixel.  Pixels that
no sample hits are ``healpy.UNSEEN``.  All pixels are RING-ordered.

This module imports nothing from the physics layers.
"""
from __future__ import annotations

import logging
from concurrent.futures import Executor
from typing import Any, Mapping, Sequence, Union, overload

import healpy as hp
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .pixel_sums import add_streams_at_pixels

logger = logging.getLogger(__name__)

__all__ = ["UNSEEN", "spin_sum", "bin_streams", "mean_maps", "RunningMaps", "coadd", "pixel_of_pointing"]

#: value of a pixel that no sample hits (healpy.UNSEEN)
UNSEEN = hp.UNSEEN


def _check_nside(nside: int) -> int:
    if isinstance(nside, bool) or not isinstance(nside, (int, np.integer)) \
            or not hp.isnsideok(int(nside), nest=True):
        raise ValueError(f"nside must be a power of 2, got {nside!r}")
    return int(nside)


def pixel_of_pointing(theta: ArrayLike, phi: ArrayLike, nside: int) -> NDArray[np.int64]:
    """RING pixel index of each pointing.

    Parameters
    ----------
    theta : array_like
        Colatitude, radians, in [0, pi].
    phi : array_like
        Longitude, radians (any value; taken modulo 2 pi).
    nside : int
        HEALPix nside, a power of 2.

    Returns
    -------
    ndarray of int64
        Pixel indices, shape of ``broadcast(theta, phi)``.

    Raises
    ------
    ValueError
        If ``nside`` is not a power of 2 or ``theta`` is outside [0, pi] or
        not finite.
    """
    nside = _check_nside(nside)
    theta = np.asarray(theta, dtype=np.float64)
    phi = np.asarray(phi, dtype=np.float64)
    if not (np.all(np.isfinite(theta)) and np.all(np.isfinite(phi))):
        raise ValueError("theta and phi must be finite")
    if np.any(theta < 0.0) or np.any(theta > np.pi):
        raise ValueError("theta must lie in [0, pi] radians")
    return np.asarray(hp.ang2pix(nside, theta, phi, nest=False), dtype=np.int64)


def _check_pixels(pixels: ArrayLike, npix: int, nside: int) -> tuple[NDArray, NDArray[np.int64]]:
    """``pixels`` as an array and raveled int64, checked to be integer RING pixels in [0, npix)."""
    pix = np.asarray(pixels)
    if pix.dtype.kind not in "iu":
        raise ValueError(f"pixels must be integers, got dtype {pix.dtype}")
    flat = pix.astype(np.int64).ravel()
    if flat.size and (flat.min() < 0 or flat.max() >= npix):
        raise ValueError(f"pixel indices must lie in [0, {npix}) for nside {nside}, "
                         f"got [{flat.min()}, {flat.max()}]")
    return pix, flat


def _check_values(v: NDArray, shape: tuple[int, ...], name: str) -> NDArray[np.float64]:
    v = np.asarray(v, dtype=np.float64)
    if v.shape != shape:
        raise ValueError(f"values{name} have shape {v.shape}, pixels have {shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"values{name} contain {np.count_nonzero(~np.isfinite(v))} "
                         "non-finite samples")
    return v.ravel()


def spin_sum(values: NDArray[np.float64], fold: tuple[int, int, int] | None) -> NDArray[np.float64]:
    """Sum of the spins of each period: (n_periods * spins * m,) -> (n_periods * m,); ``values`` if ``fold`` is None."""
    return values if fold is None else values.reshape(fold).sum(1).ravel()


def bin_streams(
    pixels: NDArray[np.int64], streams: Sequence[NDArray[np.float64]], npix: int, *,
    weight: int = 1, fold: tuple[int, int, int] | None = None, repeat: int = 1,
    workers: Executor | None = None, out: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Per-pixel sums of several streams sampled at the same pixels, and the hits.

    The one binner of the package: the paper run, the mission and the
    systematics experiments all bin with it, and :func:`mean_maps` turns its
    sums into maps.  Inputs are trusted (see :func:`coadd` for a checked call).

    Parameters
    ----------
    pixels : ndarray of int64, shape (n,)
        RING pixel of each sample.
    streams : sequence of ndarray of float64, each shape (n,)
        Sample values, K.
    npix : int
        Number of pixels of the maps, 12 nside**2.
    weight : int, optional
        Every sample counts ``weight`` times (a ring sample standing for
        ``weight`` spins).
    fold : (n_periods, spins, m), optional
        The pixels repeat every spin: ``pixels`` and each stream hold
        n_periods * spins * m samples, and the spins of each period are
        summed before binning one circle per period (the same sums with
        1/spins of the binning; hits count ``spins`` per sample).
    repeat : int, optional
        Each sample stands for ``repeat`` samples at its pixel whose values are
        already summed into it (a caller that folded the spins itself, see
        :func:`spin_sum`); hits count ``repeat`` per sample.  Ignored with ``fold``.
    workers : concurrent.futures.Executor, optional
        Fold the streams' spins as parallel tasks; the sums are one compiled
        pass over the samples (:func:`~gsc_harmonic.maps.pixel_sums.add_streams_at_pixels`,
        which releases the GIL, so callers may bin several detectors on threads).
        The arithmetic does not depend on the threads.
    out : ndarray of float64, shape (len(streams), npix), optional
        Where the sums are written.

    Returns
    -------
    sums : ndarray of float64, shape (len(streams), npix)
        Sum of ``weight`` x value per pixel, K.
    hits : ndarray of int64, shape (npix,)
        Number of samples per pixel, times ``weight``.
    """
    bins = np.asarray(pixels if fold is None else pixels.reshape(fold)[:, 0, :].ravel())
    sums = np.empty((len(streams), npix)) if out is None else out

    # the folds of the streams, as parallel tasks with workers
    if workers is not None and fold is not None and len(streams) > 1:
        folded = list(workers.map(lambda v: spin_sum(v, fold), streams))
    else:
        folded = [spin_sum(v, fold) for v in streams]
    # numpy.bincount's sums, bit for bit, in one compiled pass over the samples (maps.pixel_sums)
    sums[...] = 0.0
    h = np.zeros(npix, dtype=np.int64)
    add_streams_at_pixels(bins, folded, sums, h)
    if weight != 1:
        sums *= weight
    spins = fold[1] if fold is not None else int(repeat)
    h = h * spins if spins != 1 else h
    hits = weight * h if weight != 1 else h
    return sums, hits


def mean_maps(sums: NDArray[np.float64], hits: NDArray[np.int64]) -> NDArray[np.float64]:
    """Mean per pixel, ``sums / hits``, and ``healpy.UNSEEN`` where ``hits`` is 0.

    Parameters
    ----------
    sums : ndarray of float64, shape (..., npix)
        Per-pixel sums from :func:`bin_streams` (summed over chunks or
        detectors as needed), K.
    hits : ndarray of int, shape (npix,)
        Per-pixel counts of the same samples.

    Returns
    -------
    ndarray of float64, shape of ``sums``
        Mean maps, K.
    """
    out = np.full(sums.shape, UNSEEN)
    seen = hits > 0
    out[..., seen] = sums[..., seen] / hits[seen]
    return out


class RunningMaps:
    """Co-added maps of named streams, accumulated chunk by chunk.

    Parameters
    ----------
    names : sequence of str
        The streams, in order.
    nside : int
        HEALPix nside of the maps (RING).
    """

    def __init__(self, names: Sequence[str], nside: int) -> None:
        self.names = list(names)
        self.nside = _check_nside(nside)
        npix = hp.nside2npix(self.nside)
        self.sums = np.zeros((len(self.names), npix))
        self.hits = np.zeros(npix, dtype=np.int64)

    def add(self, pixels: NDArray[np.int64], streams: Mapping[str, NDArray[np.float64]], **kw: Any) -> None:
        """Bin one chunk: ``streams[name]`` sampled at ``pixels`` (both raveled alike); see :func:`bin_streams`."""
        sums, hits = bin_streams(pixels, [streams[n] for n in self.names], self.sums.shape[1], **kw)
        self.sums += sums
        self.hits += hits

    def maps(self) -> dict[str, NDArray[np.float64]]:
        """Mean map per stream, K, ``healpy.UNSEEN`` where unobserved."""
        return dict(zip(self.names, mean_maps(self.sums, self.hits)))


@overload
def coadd(pixels: ArrayLike, values: Mapping[str, ArrayLike], nside: int
          ) -> tuple[dict[str, NDArray[np.float64]], NDArray[np.int64]]: ...
@overload
def coadd(pixels: ArrayLike, values: ArrayLike, nside: int
          ) -> tuple[NDArray[np.float64], NDArray[np.int64]]: ...


def coadd(
    pixels: ArrayLike,
    values: Union[ArrayLike, Mapping[str, ArrayLike]],
    nside: int,
) -> tuple[Union[NDArray[np.float64], dict[str, NDArray[np.float64]]], NDArray[np.int64]]:
    """Average the samples falling in each pixel (paper Sect. 2.4).

    Parameters
    ----------
    pixels : array_like of int, any shape
        RING pixel of each sample at ``nside`` (the paper's matrix N).
    values : array_like or mapping of str to array_like
        Sample values (K), same shape as ``pixels``; or one such array per
        region, co-added with the same pixels.
    nside : int
        HEALPix nside of the output maps.

    Returns
    -------
    maps : ndarray of float64, shape (12 nside**2,), or dict of them
        Mean of the samples in each pixel, K; ``healpy.UNSEEN`` where no
        sample falls.  A dict (same keys and order) when ``values`` is one.
    hits : ndarray of int64, shape (12 nside**2,)
        Number of samples per pixel.

    Raises
    ------
    ValueError
        If ``pixels`` is not integer, a pixel is outside [0, 12 nside**2),
        shapes differ, or a value is not finite.
    """
    nside = _check_nside(nside)
    npix = hp.nside2npix(nside)
    pix, flat = _check_pixels(pixels, npix, nside)
    named = isinstance(values, Mapping)
    items = values if named else {"": values}
    streams = [_check_values(v, pix.shape, f"[{k!r}]" if named else "") for k, v in items.items()]
    sums, hits = bin_streams(flat, streams, npix)
    means = mean_maps(sums, hits)
    result: Union[NDArray[np.float64], dict[str, NDArray[np.float64]]]
    result = dict(zip(items, means)) if named else means[0]
    logger.debug("co-added %d samples into %d of %d pixels", flat.size,
                 int(np.count_nonzero(hits)), npix)
    return result, hits
