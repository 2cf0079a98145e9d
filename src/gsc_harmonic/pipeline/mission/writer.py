"""Write stage: a chunk's TOD and pointing slices into ``mission.h5`` (rank 0 only)."""
from __future__ import annotations

from concurrent.futures import Executor
from typing import Sequence

import h5py
from numpy.typing import NDArray

from ...config import MissionConfig
from ...io.hdf5_chunks import write_1d
from .chunking import ChunkPlan
from .compute import Chunk
from .layout import POINTING_COLUMNS, pointing_name, signal_name

__all__ = ["TOD_ISAL_LEVEL", "TOD_ISAL_LEVEL_REPEATING", "tod_isal_level", "write_chunk"]

#: ISA-L level (``io.hdf5_chunks.write_1d``) of the compressed chunks of a time line that never repeats
#: (files within 6 % of zlib level 1's, 9-10x faster), and of one that repeats every spin or every few
#: spins (``ChunkPlan.fold_spins``), whose repeats level 0 finds (files 1.3-1.6x zlib level 1's, 7-11x
#: faster; levels 1 and 2 find them less well there).  Measured on the mission's own TOD, one thread per
#: chunk: ``validate/benchmark_tod_compression.py`` (docs/performance.md).
TOD_ISAL_LEVEL = 1
TOD_ISAL_LEVEL_REPEATING = 0


def tod_isal_level(plan: ChunkPlan) -> int:
    """ISA-L level of the plan's time-line chunks: :data:`TOD_ISAL_LEVEL_REPEATING` or :data:`TOD_ISAL_LEVEL`."""
    return TOD_ISAL_LEVEL_REPEATING if plan.fold_spins is not None else TOD_ISAL_LEVEL


def write_chunk(f: h5py.File, plan: ChunkPlan, c: int, chunk: Chunk, regions: Sequence[str],
                options: MissionConfig, workers: Executor | None = None) -> None:
    """Store chunk c's signals (``write_tod``) and pointing (``write_pointing``) in their slices.

    A ring set's rows go in as they are; a time line's compressed HDF5 chunks are
    deflated by ISA-L on ``workers`` (:func:`gsc_harmonic.io.hdf5_chunks.write_1d`, at
    :func:`tod_isal_level`: the same values through the dataset's deflate filter).
    """
    p0, p1 = plan.periods(c)
    k0, _ = plan.samples(c)
    m = plan.per_detector(c)
    for i, d in enumerate(plan.detectors):
        sl = slice(i * m, (i + 1) * m)
        if options.write_tod:
            for r in regions:
                g = chunk.sig[i][r]
                _put(f[signal_name(d.name, r)], plan, p0, p1, k0, g.astype(plan.tod_dtype, copy=False)
                     if plan.rings else g, workers)
        if options.write_pointing:
            columns = [chunk.ptg[sl, col] for col in range(3)] + [chunk.pix[sl]]
            for a, v in zip(POINTING_COLUMNS, columns):
                _put(f[pointing_name(d.name, a)], plan, p0, p1, k0, v, workers)


def _put(ds: h5py.Dataset, plan: ChunkPlan, p0: int, p1: int, k0: int, values: NDArray,
         workers: Executor | None) -> None:
    """Rows p0 <= p < p1 of a ring set, or the time line from sample k0 on."""
    if plan.rings:
        ds[p0:p1, :] = values.reshape(p1 - p0, plan.samples_per_spin)
    else:  # deflate of whole HDF5 chunks spread over the threads (the same values)
        write_1d(ds, k0, values, workers, isal_level=tod_isal_level(plan))
