"""Pointing stage: the ducc0 pointings and RING pixels of a chunk, every detector concatenated."""
from __future__ import annotations

import math

import ducc0
import numpy as np
from numpy.typing import NDArray

from ...scan.planck import PlanckScan
from .chunking import ChunkPlan

__all__ = ["ChunkPointing", "pilot_pointing", "pixel_of_pointing_fast"]


def pixel_of_pointing_fast(ptg: NDArray[np.float64], nside: int, nthreads: int = 1) -> NDArray[np.int64]:
    """RING pixel of the beam centres of pointings (n, 3) (threaded ``ducc0.healpix``; equals ``healpy.ang2pix``)."""
    return ducc0.healpix.Healpix_Base(int(nside), "RING").ang2pix(ptg[:, :2], nthreads=int(nthreads))


def pilot_pointing(scan: PlanckScan, n_samples: int = 20_000) -> NDArray[np.float64]:
    """About ``n_samples`` pointings (n, 3) of the mission: a whole circle of evenly spread periods, per detector."""
    spin = max(1, int(math.ceil(scan.samples_per_spin_float)))
    n_circles = max(1, min(scan.n_periods, int(round(n_samples / (spin * len(scan.detectors))))))
    periods = np.unique(np.linspace(0, scan.n_periods - 1, n_circles).round().astype(np.int64))
    first = scan.period_first_sample(periods)
    last = scan.period_first_sample(periods + 1)
    out = [scan.pointing(int(a), int(min(a + spin, b)), d) for d in scan.detectors for a, b in zip(first, last)]
    return np.concatenate(out)


class ChunkPointing:
    """Pointings (n_det * m, 3) and pixels (n_det * m,) of chunk c, detector after detector.

    With ring sets, one circle per period (``PlanckScan.ring_pointing``); otherwise the
    time line (``PlanckScan.pointing``; with resampled circles
    ``PlanckScan.pointing_detectors``, the same bits for all detectors at once: the
    pixels and psi of every sample), written into one of two reused buffers: a
    caller's i-th chunk uses ``slot = i % 2``, so a prefetched chunk never overwrites
    the one being processed, and no chunk pays the page faults of a fresh array.
    """

    def __init__(self, scan: PlanckScan, plan: ChunkPlan, nthreads: int = 1) -> None:
        self.scan = scan
        self.plan = plan
        self.nthreads = int(nthreads)
        self._buffers: dict[int, tuple[NDArray[np.float64], NDArray[np.int64]]] = {}

    def __call__(self, c: int, slot: int = 0) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        plan, scan = self.plan, self.scan
        p0, p1 = plan.periods(c)
        if plan.rings:
            ptg = np.concatenate([scan.ring_pointing(np.arange(p0, p1), d).reshape(-1, 3) for d in plan.detectors])
            return ptg, pixel_of_pointing_fast(ptg, plan.nside, self.nthreads)
        k0, k1 = plan.samples(c)
        n = plan.n_det * plan.per_detector(c)
        if slot not in self._buffers:
            longest = plan.longest_chunk
            self._buffers[slot] = (np.empty((longest, 3)), np.empty(longest, dtype=np.int64))
        ptg, pix = self._buffers[slot][0][:n], self._buffers[slot][1][:n]
        if plan.circles is not None:
            self._circles(c, ptg.reshape(plan.n_det, -1, 3), pix.reshape(plan.n_det, -1))
            return ptg, pix
        for i, d in enumerate(plan.detectors):
            sl = slice(i * (k1 - k0), (i + 1) * (k1 - k0))
            scan.pointing(k0, k1, d, nthreads=self.nthreads, out=ptg[sl], pixel_nside=plan.nside, pixel_out=pix[sl])
        return ptg, pix

    def _circles(self, c: int, ptg: NDArray[np.float64], pix: NDArray[np.int64]) -> None:
        """Resampled circles: every detector's pointing and pixels (n_det, m, 3), (n_det, m) of chunk c.

        The time line (``PlanckScan.pointing_detectors``); when the phases repeat every ``repeat``
        samples, each period's first repeat, copied to the others unless the plan is compact.
        """
        plan, scan = self.plan, self.scan
        p0, p1 = plan.periods(c)
        lows, highs = plan.first[p0:p1], plan.first[p0 + 1:p1 + 1]
        m = plan.circles.repeat
        if m is None or plan.compact:
            ends = highs if m is None else lows + m
            scan.pointing_detectors(list(zip(lows, ends)), plan.detectors, out=ptg, pixel_nside=plan.nside,
                                    pixel_out=pix, nthreads=self.nthreads)
            return
        k0, n_rep = int(lows[0]), (p1 - p0) * m
        ring, ring_pix = np.empty((plan.n_det, n_rep, 3)), np.empty((plan.n_det, n_rep), dtype=np.int64)
        scan.pointing_detectors(list(zip(lows, lows + m)), plan.detectors, out=ring, pixel_nside=plan.nside,
                                pixel_out=ring_pix, nthreads=self.nthreads)
        for i, (lo, hi) in enumerate(zip(lows - k0, highs - k0)):  # copy each period's repeat to the others
            for r in range(int(lo), int(hi), m):
                ptg[:, r:r + m] = ring[:, i * m:(i + 1) * m]
                pix[:, r:r + m] = ring_pix[:, i * m:(i + 1) * m]
