"""How a mission is cut into chunks of whole pointing periods, and what each chunk holds.

:class:`ChunkPlan` is derived once from the scan and the ``[mission]`` options;
every stage (pointing, binning, writing, committing) reads its chunk bounds,
the TOD layout (ring sets or time line), the map weights and whether the time
line's values come from resampled circles from it.  With ``ring_set_reuse``:

* phases that repeat (:attr:`~gsc_harmonic.scan.planck.PlanckScan.phases_repeat`): ring sets;
* a held (stepped) axis whose phases do not repeat: resampled circles
  (:mod:`.circle_resampling`), stored as a time line;
* a continuously moving axis: the brute-force time line (no circle is held).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import healpy as hp
import numpy as np
from numpy.typing import NDArray

from ...config import MissionConfig
from ...scan.planck import Detector, PlanckScan
from .circle_resampling import NUFFT_METHOD, ONE_PASS_METHOD, CircleSpec, circle_spec

log = logging.getLogger(__name__)

__all__ = ["ChunkPlan", "mission_npoints", "resamples_circles"]


def resamples_circles(scan: PlanckScan, ring_set_reuse: bool) -> bool:
    """Whether a mission's time line comes from resampled circles: reuse on, axis held, phases not repeating."""
    return bool(ring_set_reuse and scan.axis_motion == "stepped" and not scan.phases_repeat)


def mission_npoints(scan: PlanckScan, ring_set_reuse: bool, lmax: int | None = None) -> int:
    """Pointings each region's interpolator evaluates over the whole mission (all detectors).

    With ring-set reuse and phases that repeat, one circle per period and detector; with
    resampled circles (reuse on, stepped axis, phases not repeating; ``lmax``, the regions'
    largest, given) one circle of :func:`~.circle_resampling.circle_spec` ``(lmax).n_phase``
    phases per period and detector; otherwise every sample: the ``npoints`` hint the engine
    is built with.
    """
    if ring_set_reuse and scan.phases_repeat:
        per_det = scan.n_periods * int(scan.samples_per_spin)
    elif lmax is not None and resamples_circles(scan, ring_set_reuse):
        per_det = scan.n_periods * circle_spec(int(lmax)).n_phase
    else:
        per_det = scan.n_samples
    return len(scan.detectors) * per_det


@dataclass(frozen=True)
class ChunkPlan:
    """Chunks, TOD layout and map weights of a mission (docs/file_formats.md, ``mission.h5``).

    Attributes
    ----------
    detectors : list of Detector
    nside, npix : int
        HEALPix resolution of the maps and pixels.
    rings : bool
        Ring sets (one circle per period, observed ``spins_per_period`` times) or a time line.
    n_periods, chunk_periods, n_chunks, n_samples : int
    samples_per_spin, spins_per_period : int or None
        Set with ring sets only.
    fold_spins : int or None
        A time line whose pointing repeats every spin: the maps add the spins of each
        period before binning one circle (``maps.binning.bin_streams``' ``fold``); where the
        phases repeat every q spins (``PlanckScan.repeat_samples``, a time line or resampled
        circles that are not compact), the repeats.
    weight : int
        Times each binned sample counts (``spins_per_period`` for a ring set, the repeats
        of a period for compact resampled circles, else 1).
    first : ndarray of int64, shape (n_periods + 1,)
        First sample of each period, and the sample count at the end.
    tod_dtype : numpy dtype of the stored TOD.
    polarized : bool
        The bin stage also accumulates the I, Q, U normal equations
        (:mod:`gsc_harmonic.pipeline.polarization`).
    circles : CircleSpec or None
        Resampled circles (a time line whose values come from each period's held circle,
        :mod:`.circle_resampling`), or None.
    compact : bool
        Resampled circles whose phases repeat, neither TOD nor pointing written: the stages
        compute and bin only each period's first repeat (``circles.repeat`` samples), each
        sample counting ``weight`` times, as a ring set's.
    """

    detectors: list[Detector]
    nside: int
    npix: int
    rings: bool
    n_periods: int
    chunk_periods: int
    n_chunks: int
    n_samples: int
    samples_per_spin: int | None
    spins_per_period: int | None
    fold_spins: int | None
    weight: int
    first: NDArray[np.int64]
    tod_dtype: type
    polarized: bool = False
    circles: CircleSpec | None = None
    compact: bool = False

    @classmethod
    def from_scan(cls, scan: PlanckScan, options: MissionConfig, nside: int, polarized: bool = False,
                  lmax: int | None = None) -> "ChunkPlan":
        """The plan of a mission; ``lmax`` (the regions' largest) enables resampled circles."""
        rings = bool(options.ring_set_reuse and scan.phases_repeat)
        writes = bool(options.write_tod or options.write_pointing)
        circles = None
        if lmax is not None and resamples_circles(scan, options.ring_set_reuse):
            one_pass = scan.repeat_samples is None and not writes
            circles = circle_spec(int(lmax), repeat=scan.repeat_samples,
                                  method=ONE_PASS_METHOD if one_pass else NUFFT_METHOD)
        if options.ring_set_reuse and not rings:
            log.info("ring sets off: sample phases do not repeat (axis_motion=%s, %.6g samples per spin, %.6g spins "
                     "per period); %s", scan.axis_motion, scan.samples_per_spin_float,
                     scan.pointing_period / scan.spin_period,
                     f"time line from resampled circles of {circles.n_phase} phases ({circles.method})" if circles is not None
                     else "brute-force time line")
        n_periods, cp = scan.n_periods, int(options.chunk_periods)
        nspp = scan.spins_per_period if rings else None
        repeats = None if circles is None or circles.repeat is None else int(scan.samples_per_period) // circles.repeat
        compact = repeats is not None and not writes
        if not rings and scan.phases_repeat:  # PlanckScan.pointing copies each period's circle to its spins
            fold = int(scan.spins_per_period)
        elif scan.repeat_samples is not None and not compact:
            # PlanckScan.pointing (and resampled circles) copy each period's first repeat to the
            # others; chunks hold whole periods, so whole repeats
            fold = int(scan.samples_per_period) // int(scan.repeat_samples)
        else:
            fold = None
        return cls(detectors=list(scan.detectors), nside=int(nside), npix=hp.nside2npix(int(nside)), rings=rings,
                   n_periods=n_periods, chunk_periods=cp, n_chunks=-(-n_periods // cp), n_samples=scan.n_samples,
                   samples_per_spin=scan.samples_per_spin if rings else None, spins_per_period=nspp,
                   fold_spins=fold, weight=int(nspp) if rings else (repeats if compact else 1),
                   first=scan.period_first_sample(np.arange(n_periods + 1)),
                   tod_dtype=np.float64 if options.tod_precision == "float64" else np.float32,
                   polarized=bool(polarized), circles=circles, compact=compact)

    @property
    def one_pass(self) -> bool:
        """Resampled circles whose phases never repeat, neither TOD nor pointing written (``circles.method``):
        each sample's pointing, value and sums in one compiled pass (:mod:`.one_pass`), no time line."""
        return self.circles is not None and self.circles.method == ONE_PASS_METHOD

    @property
    def layout(self) -> str:
        """``"ring_set"`` or ``"timeline"``: the root attribute ``layout``."""
        return "ring_set" if self.rings else "timeline"

    @property
    def n_det(self) -> int:
        return len(self.detectors)

    @property
    def tod_shape(self) -> tuple[int, ...]:
        """Shape of one ``signal/<det>/<region>`` dataset."""
        return (self.n_periods, self.samples_per_spin) if self.rings else (self.n_samples,)

    @property
    def longest_chunk(self) -> int:
        """Samples (all detectors) of the longest chunk's time line."""
        ends = self.first[np.minimum(np.arange(self.n_chunks + 1) * self.chunk_periods, self.n_periods)]
        return self.n_det * int(np.max(np.diff(ends)))

    def periods(self, c: int) -> tuple[int, int]:
        """Periods p0 <= p < p1 of chunk c."""
        return c * self.chunk_periods, min((c + 1) * self.chunk_periods, self.n_periods)

    def samples(self, c: int) -> tuple[int, int]:
        """Time-line samples k0 <= k < k1 (per detector) of chunk c."""
        p0, p1 = self.periods(c)
        return int(self.first[p0]), int(self.first[p1])

    def per_detector(self, c: int) -> int:
        """Computed samples per detector of chunk c (one circle per period with ring sets, one repeat if compact)."""
        p0, p1 = self.periods(c)
        if self.rings:
            return (p1 - p0) * int(self.samples_per_spin)
        if self.compact:
            return (p1 - p0) * int(self.circles.repeat)
        k0, k1 = self.samples(c)
        return k1 - k0

    def interpolated(self, c: int) -> int:
        """Pointings (all detectors) the interpolators evaluate for chunk c."""
        if self.circles is not None:
            p0, p1 = self.periods(c)
            return self.n_det * (p1 - p0) * self.circles.n_phase
        return self.n_det * self.per_detector(c)

    def fold(self, c: int) -> tuple[int, int, int] | None:
        """``bin_streams``' ``fold`` of chunk c: (periods, spins, samples per spin), or None."""
        if self.fold_spins is None:
            return None
        p0, p1 = self.periods(c)
        return (p1 - p0, self.fold_spins, self.per_detector(c) // ((p1 - p0) * self.fold_spins))

    def samples_before(self, c: int) -> int:
        """Time-line samples (all detectors) before chunk c: the progress bar's position."""
        return self.n_det * int(self.first[min(c * self.chunk_periods, self.n_periods)])
