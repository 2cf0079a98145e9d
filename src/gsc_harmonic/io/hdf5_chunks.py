"""Writing 1-D HDF5 time lines chunk by chunk, with the compression spread over threads.

HDF5 runs its filter pipeline (shuffle, deflate) on the calling thread, so
writing a compressed time line occupies one core while the others wait.  For
the whole HDF5 chunks a write covers, :func:`write_1d` does the pipeline's work
itself on a thread pool (the compiled byte shuffle, :func:`zlib.compress` and
ISA-L's compress release the GIL) and stores the results with
``write_direct_chunk``; with zlib the file is the one HDF5 would have written,
read back by any HDF5 reader through the dataset's own filters.  A chunked dataset without filters takes the same path
with the chunk's bytes as they are (on the calling thread), past HDF5's chunk
cache and its element-wise type conversion: a float64 time line into a float32
dataset took 2.1 instead of 2.9 ns per sample (``validate/benchmark_tod_write.py``).
Parts of the range that only partly cover a chunk, and datasets with any other
pipeline, go through the ordinary ``ds[k0:k1] = data``.

The pipelines handled are exactly: no filter; the HDF5 deflate filter
(``H5Z_FILTER_DEFLATE``, a zlib stream at the dataset's level), optionally preceded
by the shuffle filter (``H5Z_FILTER_SHUFFLE``: byte j of every element,
j = 0 ... itemsize - 1, in turn).  Every value is cast to the dataset's dtype by numpy
(IEEE round to nearest) whichever path it takes.

With ``isal_level`` the deflate streams of whole chunks come from ISA-L (``isal.isal_zlib``,
levels 0 ... 3) instead of zlib: zlib-format streams of the same shuffled bytes, which the
dataset's own deflate filter decodes like any other, so every reader gets the same values; only
the stored bytes (and their size) differ from HDF5's.  On the mission's own time lines, the
levels the mission uses (0 where they repeat, 1 where they never do) deflated 7-11x faster than
zlib's level 1 (``validate/benchmark_tod_compression.py``, docs/performance.md).
"""
from __future__ import annotations

import zlib
from concurrent.futures import Executor

import numba
import numpy as np
from isal import isal_zlib
from numpy.typing import NDArray

__all__ = ["ISAL_LEVELS", "write_1d", "chunk_pipeline"]

_H5Z_FILTER_DEFLATE = 1
_H5Z_FILTER_SHUFFLE = 2


def chunk_pipeline(ds) -> tuple[bool, int | None] | None:
    """The pipeline of a 1-D chunked numeric dataset that :func:`write_1d` encodes itself, else None.

    ``(shuffle, level)`` for [shuffle,] deflate at ``level``; ``(False, None)`` for no filter at all.
    """
    if ds.ndim != 1 or ds.chunks is None or ds.dtype.byteorder not in ("=", "<", "|") or ds.dtype.kind not in "fiu":
        return None
    plist = ds.id.get_create_plist()
    filters = [plist.get_filter(i) for i in range(plist.get_nfilters())]
    ids = [flt[0] for flt in filters]
    if not ids:
        return False, None
    if ids == [_H5Z_FILTER_DEFLATE]:
        shuffle = False
    elif ids == [_H5Z_FILTER_SHUFFLE, _H5Z_FILTER_DEFLATE]:
        shuffle = True
    else:
        return None
    level = int(filters[-1][2][0]) if len(filters[-1][2]) else 6
    return shuffle, level


#: ISA-L's compression levels (``isal.isal_zlib``)
ISAL_LEVELS = (0, 1, 2, 3)


@numba.njit(nogil=True, cache=True)
def _shuffle_words(words, out):
    """Byte j of every word, j = 0 ... itemsize - 1 in turn (little-endian words, as read from memory)."""
    n = words.shape[0]
    for j in range(words.itemsize):  # one byte plane per pass: the inner loop vectorises
        shift = 8 * j
        plane = out[j * n:(j + 1) * n]
        for i in range(n):
            plane[i] = (words[i] >> shift) & 0xFF


def _shuffled(raw: NDArray) -> NDArray[np.uint8]:
    """HDF5's shuffle filter of a contiguous array: its bytes reordered byte plane by byte plane.

    4- and 8-byte elements in compiled passes over their words, one per byte plane; numpy's
    transposed copy of the (n, itemsize) byte view, a strided gather, took 1.2 against 0.5 ns per
    float32 element and 2.4 against 1.1-1.3 per 8-byte one (ad hoc, 117,000 elements, one thread,
    docs/performance.md).  Other sizes, and a big-endian machine, take that copy.
    """
    if raw.itemsize in (4, 8) and np.little_endian:
        words = raw.view(np.uint32 if raw.itemsize == 4 else np.uint64)
        out = np.empty(raw.nbytes, dtype=np.uint8)
        _shuffle_words(words, out)
        return out
    return np.ascontiguousarray(raw.view(np.uint8).reshape(-1, raw.itemsize).T)


def _encode(block: NDArray, dtype: np.dtype, shuffle: bool, level: int | None, out: NDArray | None = None,
            isal_level: int | None = None):
    """The stored bytes of one whole chunk: ``block`` cast to ``dtype``, [shuffled,] [deflated].

    Without deflate, into ``out`` (a reused buffer of the chunk's dtype and length) when given.
    Deflate is zlib's at ``level``, or ISA-L's at ``isal_level`` when that is given.
    """
    if level is None and out is not None:
        np.copyto(out, block, casting="unsafe")
        return out
    raw = np.ascontiguousarray(block, dtype=dtype)
    if level is None:
        return raw
    if shuffle and raw.itemsize > 1:
        raw = _shuffled(raw)
    return zlib.compress(raw, level) if isal_level is None else isal_zlib.compress(raw, isal_level)


def _assign(ds, k0: int, data: NDArray) -> None:
    """``ds[k0:k0 + len(data)] = data``; a float array of another float dtype cast by numpy first.

    numpy's cast is vectorised and IEEE round to nearest, the cast of the direct path
    (:func:`_encode`), so a value is stored with the same bits whichever path it takes.  HDF5's
    own conversion runs element by element on the calling thread and agrees except in the half
    ulp above FLT_MAX, which it turns into inf where IEEE rounding gives FLT_MAX.
    """
    if data.dtype != ds.dtype and data.dtype.kind == "f" and ds.dtype.kind == "f":
        data = data.astype(ds.dtype)
    ds[k0:k0 + data.shape[0]] = data


def write_1d(ds, k0: int, data: NDArray, pool: Executor | None = None, isal_level: int | None = None) -> None:
    """``ds[k0:k0 + len(data)] = data``, storing the whole chunks it covers directly (compressed on ``pool``).

    Parameters
    ----------
    ds : h5py.Dataset
        1-D dataset; a chunked numeric dataset in native byte order without filters, or
        with [shuffle,] deflate (and a ``pool``), takes the direct path (:func:`chunk_pipeline`)
        for ``data`` of its dtype or, float to float, of another; anything else is written the
        ordinary way.
    k0 : int
        First element written.
    data : array (n,)
        Values, cast to the dataset's dtype (as an ordinary write does; float to float by numpy,
        :func:`_assign`).
    pool : Executor, optional
        Threads for the compression; ``None``: a compressed dataset is written the ordinary way.
    isal_level : int, optional
        Deflate the whole chunks with ISA-L at this level (0 ... 3, module docstring) instead of
        zlib at the dataset's level; the partial chunks at the ends stay HDF5's own.  It takes
        effect on the ``pool`` path only: without one, or for a dataset without deflate, the level
        is checked and the data written as above.
    """
    if isal_level is not None and isal_level not in ISAL_LEVELS:
        raise ValueError(f"write_1d: isal_level = {isal_level!r} must be one of {ISAL_LEVELS} or None")
    data = np.asarray(data)
    k0, k1 = int(k0), int(k0) + data.shape[0]
    pipe = chunk_pipeline(ds)
    same_kind = data.dtype == ds.dtype or (data.dtype.kind == "f" and ds.dtype.kind == "f")
    if pipe is not None and ((pipe[1] is not None and pool is None) or not same_kind):
        pipe = None  # HDF5's own filters, or its conversion of other kinds (e.g. int to a narrower int)
    if pipe is None or k1 <= k0:
        _assign(ds, k0, data)
        return
    shuffle, level = pipe
    size = int(ds.chunks[0])
    first, last = -(-k0 // size), k1 // size  # chunks [first, last) lie wholly inside [k0, k1)
    if last <= first:
        _assign(ds, k0, data)
        return
    a, b = first * size, last * size
    if a > k0:
        _assign(ds, k0, data[:a - k0])
    if k1 > b:
        _assign(ds, b, data[b - k0:])
    starts = range(a, b, size)
    if level is None:  # the bytes as they are: one reused buffer (HDF5 has taken them when the call returns)
        buf = np.empty(size, dtype=ds.dtype)
        payloads = (_encode(data[s - k0:s - k0 + size], ds.dtype, shuffle, level, buf) for s in starts)
    else:
        payloads = pool.map(lambda s: _encode(data[s - k0:s - k0 + size], ds.dtype, shuffle, level, None, isal_level),
                            starts)
    for s, payload in zip(starts, payloads):
        ds.id.write_direct_chunk((s,), payload, filter_mask=0)
