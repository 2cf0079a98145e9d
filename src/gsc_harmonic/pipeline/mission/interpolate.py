"""Interpolate stage: each region's signal (K) at a chunk's pointings, per detector.

With ring sets or a time line every pointing of the chunk is interpolated
(:func:`interpolate_chunk`); with resampled circles each period's held circle is
interpolated at ``n_phase`` uniform phases and resampled along the time line
(:func:`interpolate_circles`, :mod:`.circle_resampling`).
"""
from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

from ...convolve.harmonic import HarmonicEngine
from ...scan.phase_pieces import spin_phase
from ...scan.planck import PlanckScan
from .chunking import ChunkPlan
from .circle_resampling import CircleResampler, circle_pointing

__all__ = ["held_circles", "interpolate_chunk", "interpolate_circles"]


def interpolate_chunk(engine: HarmonicEngine, ptg: NDArray[np.float64], n_det: int) -> list[dict[str, NDArray]]:
    """Per detector (``ptg`` holds n_det equal blocks), region name -> G_r (K).

    One ``interpol`` call per region whose output is used as it is (no copy); the
    pointing of :class:`~gsc_harmonic.scan.planck.PlanckScan` is in range by
    construction, so it is not checked again.
    """
    m = ptg.shape[0] // n_det
    return [engine.convolve_pointing(ptg[i * m:(i + 1) * m], check=False) for i in range(n_det)]


def interpolate_circles(engine: HarmonicEngine, scan: PlanckScan, plan: ChunkPlan, c: int,
                        nthreads: int = 1) -> list[dict[str, NDArray]]:
    """Per detector, region name -> G_r (K) on chunk c's time line, from resampled circles.

    The held circle of every period and detector of the chunk at ``plan.circles.n_phase``
    phases goes through the engine in one ``interpol`` call per region; each period's circles
    (all detectors and regions) are then resampled at its samples' spin phases
    (:meth:`~gsc_harmonic.scan.planck.PlanckScan.spin_phase`), each region at its own band
    limit (``HarmonicSettings.lmax``).  When the phases repeat every ``plan.circles.repeat``
    samples, only each period's first repeat is resampled, then copied to the others (or kept
    alone if ``plan.compact``).  A period's phases are the phases of samples 0, 1, ... shifted
    by its first sample's: one :class:`~.circle_resampling.CircleResampler` (kept for the next
    chunk) serves every period.
    Accuracy: :mod:`.circle_resampling`.
    """
    circles = held_circles(engine, scan, plan, c)
    spec = plan.circles
    p0, p1 = plan.periods(c)
    n = spec.n_phase
    regions = [r.name for r in engine.regions]
    lmax = np.repeat([int(s.lmax) for s in engine.settings], plan.n_det)
    longest = int(np.diff(plan.first).max()) if spec.repeat is None else int(spec.repeat)
    resampler = _resampler(float(scan.samples_per_spin_float), longest, int(lmax.max()), float(spec.epsilon),
                           int(nthreads))
    out = [{r: np.empty(plan.per_detector(c)) for r in regions} for _ in range(plan.n_det)]
    at = 0
    for i, p in enumerate(range(p0, p1)):
        lo, hi = int(plan.first[p]), int(plan.first[p + 1])
        m = hi - lo if spec.repeat is None else spec.repeat  # the phases repeat every m samples
        size = m if plan.compact else hi - lo  # compact: only the first repeat is kept
        shift = float(scan.spin_phase(np.array([lo]))[0])  # samples lo + j are at phase omega_j + shift
        vals = resampler(circles[:, :, i].reshape(-1, n), lmax, shift, m)
        for j, r in enumerate(regions):
            for d in range(plan.n_det):
                out[d][r][at:at + size].reshape(-1, m)[...] = vals[j * plan.n_det + d]
        at += size
    return out


def held_circles(engine: HarmonicEngine, scan: PlanckScan, plan: ChunkPlan, c: int) -> NDArray[np.float64]:
    """Each region's held circle of every detector and period of chunk c: (n_reg, n_det, n_per, n_phase), K.

    Point j of a circle is at spin phase 2 pi j / n_phase (:func:`~.circle_resampling.circle_pointing`);
    one ``interpol`` call per region for the whole chunk.
    """
    spec = plan.circles
    if spec is None:
        raise ValueError("held_circles: the plan does not resample circles (ChunkPlan.circles is None)")
    p0, p1 = plan.periods(c)
    n_per, n = p1 - p0, spec.n_phase
    ptg = np.concatenate([circle_pointing(scan, np.arange(p0, p1), d, n).reshape(-1, 3) for d in plan.detectors])
    fine = engine.convolve_pointing(ptg, check=False)
    # region-major: the detectors of one region pair up in one complex transform of the resampling
    return np.stack([fine[r.name].reshape(plan.n_det, n_per, n) for r in engine.regions])


@functools.lru_cache(maxsize=2)
def _resampler(nu: float, longest: int, top: int, epsilon: float, nthreads: int) -> CircleResampler:
    """The resampler of a mission: the phases of samples 0 ... ``longest`` - 1 at ``nu`` samples per spin."""
    return CircleResampler(spin_phase(np.arange(longest), nu), top, epsilon=epsilon, nthreads=nthreads)
