"""The Planck-like scan: 1 rpm spin, hourly re-pointed spin axis, 32.5 Hz sampling, a real time line.

:class:`PlanckScan` samples the frame construction of :mod:`gsc_harmonic.scan.frames`
(shared with the paper's :class:`~gsc_harmonic.scan.paper.ScanGeometry`) at sample
times k / f_s, for each :class:`Detector`; :meth:`PlanckScan.pointing` is the fast
quaternion path (:mod:`gsc_harmonic.scan.quaternions`), :meth:`PlanckScan.beam_frames`
the 3x3 frame path.  The conventions (time line, stepped or continuous spin axis,
polarisation angle, fast pointing and its accuracy, sources of the defaults) are
docs/conventions.md #15-#16 and its section "Planck-like scan".  Radians, seconds, Hz.
"""
from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from ..config import AXIS_MOTIONS
from ..conventions import ecliptic_to_galactic_matrix, frames_to_euler, rot_z, rotate_frames
from ..units import JULIAN_YEAR_S
from .frames import anti_sun_direction, beam_frames, beam_offset_rotation, in_coord, spin_axis, telescope_frames
from .phase_pieces import HalfPhase, run_each, run_ranges, spin_phase, tile_into, whole_number
from .phase_pieces import pieces as piece_grid
from .pointing_kernels import held_pointing, knot_pointing
from .quaternions import pointing_to_quaternion, quat_mul

__all__ = ["Detector", "PlanckScan", "DEFAULT_DETECTORS", "SUN_RATE", "MAX_REPEAT_SAMPLES"]

#: Mean angular rate of the anti-Sun direction along the ecliptic, rad/s (2 pi per Julian year).
SUN_RATE = 2.0 * np.pi / JULIAN_YEAR_S


@dataclass(frozen=True)
class Detector:
    """One horn in the focal plane.

    Parameters
    ----------
    name : str
        Label (an HDF5 group name: letters, digits, ``_``, ``-``, ``.``).
    theta_b, phi_b : float
        Beam-centre colatitude ([0, pi/2)) and longitude in the telescope frame, radians.
    psi_pol : float
        Polarisation angle, radians: rotation of the pattern's frame about the
        beam axis, from x_bf toward y_bf (0 = the geometric beam frame).
    """

    name: str
    theta_b: float
    phi_b: float
    psi_pol: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or "/" in self.name or self.name.startswith("."):
            raise ValueError(f"Detector.name = {self.name!r}: must be a non-empty name without '/'")
        if not (np.isfinite(self.theta_b) and 0.0 <= self.theta_b < 0.5 * np.pi):
            raise ValueError(f"Detector {self.name!r}: theta_b = {np.degrees(self.theta_b)!r} deg must be in [0, 90)")
        if not (np.isfinite(self.phi_b) and np.isfinite(self.psi_pol)):
            raise ValueError(f"Detector {self.name!r}: phi_b and psi_pol must be finite")

    def beam_rotation(self) -> NDArray[np.float64]:
        """Q (telescope components), (3, 3): column k is beam axis k.

        R_z(phi_B) R_y(theta_B) R_z(-phi_B) R_z(psi_pol): the beam offset
        (:func:`~gsc_harmonic.scan.frames.beam_offset_rotation`), then the polarisation angle.
        """
        return beam_offset_rotation(self.theta_b, self.phi_b) @ rot_z(self.psi_pol)


#: The paper's 30 GHz horn and its mirror image about the telescope's symmetry plane.
DEFAULT_DETECTORS: tuple[Detector, ...] = (
    Detector("lfi30_a", np.radians(5.62), np.radians(126.03), 0.0),
    Detector("lfi30_b", np.radians(5.62), np.radians(233.97), 0.0),  # 360 - 126.03
)


_BLOCK = 64
#: knots per cached block of a continuous axis's (A, B): a block's numpy set-up costs ~0.5 ms whatever
#: its size up to ~256 knots, so 64 knots (2 h at one knot per spin) cost ~4 ns per sample, 1024 ~0.6
_KNOT_BLOCK = 1024
#: longest repeat (samples) that :meth:`PlanckScan.pointing` computes once and copies (24 MiB of pointing)
MAX_REPEAT_SAMPLES = 1 << 20


@functools.lru_cache(maxsize=16)
def _block_quaternions(scan: "PlanckScan", block: int, detector: Detector) -> NDArray[np.float64]:
    """(A, B) of periods block * _BLOCK ... + _BLOCK - 1, shape (_BLOCK, 2, 4) (see PlanckScan.period_quaternions)."""
    return _axis_quaternions(scan, scan.period_spin_axes(block * _BLOCK + np.arange(_BLOCK)), detector)


@functools.lru_cache(maxsize=16)
def _block_knot_quaternions(scan: "PlanckScan", block: int, detector: Detector) -> NDArray[np.float64]:
    """(A, B) at knots j = block * _KNOT_BLOCK ... + _KNOT_BLOCK - 1 (t_j = j * knot spacing), (_KNOT_BLOCK, 2, 4)."""
    t = (block * _KNOT_BLOCK + np.arange(_KNOT_BLOCK)) * scan.knot_spacing
    return _axis_quaternions(scan, scan.spin_axis_at(t), detector)


def _axis_quaternions(scan: "PlanckScan", s_e: NDArray[np.float64], detector: Detector) -> NDArray[np.float64]:
    """(A, B), shape (n, 2, 4), for spin axes s_e (n, 3) (ecliptic): q(omega) = cos(omega/2) A + sin(omega/2) B."""
    m = ecliptic_to_galactic_matrix()
    n = s_e.shape[0]
    f0 = rotate_frames(scan.beam_frames_ecliptic(s_e, np.zeros(n), detector), m)
    a = pointing_to_quaternion(frames_to_euler(f0))
    s_g = np.einsum("ij,kj->ik", s_e, m)
    b = quat_mul(np.concatenate([np.zeros((n, 1)), -s_g], -1), a)
    out = np.stack([a, b], 1)
    out.setflags(write=False)
    return out


# ----------------------------------------------------------------------------
# Scan
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class PlanckScan:
    """Planck-like scanning strategy (docs/conventions.md, section "Planck-like scan", for every convention).

    Parameters
    ----------
    alpha : float
        Spin axis to line of sight, radians, in (0, pi).  Default 85 deg.
    spin_period : float
        Seconds per spin (60 s = 1 rpm).
    sample_rate : float
        Detector sampling frequency, Hz (32.5 Hz: LFI 30 GHz).
    pointing_period : float
        Time the spin axis is held fixed, seconds (default 3600).
    spin_axis_rate : float
        Rate of the anti-Sun longitude, rad/s (default :data:`SUN_RATE`; 0 = fixed axis).
    lambda0 : float
        Ecliptic longitude of the anti-Sun direction at t = 0, radians.
    beta : float
        Precession (cycloid) opening angle, radians, in [0, pi/2); 0 = none.
    precession_period : float
        Precession period, seconds (default half a Julian year).
    axis_motion : {"stepped", "continuous"}
        Spin axis held per pointing period (evaluated at its start) or moving every sample.
    mission_duration : float
        Seconds; the mission is ``ceil(mission_duration / pointing_period)`` whole periods.
    detectors : tuple of Detector
        Horns (default :data:`DEFAULT_DETECTORS`).
    """

    alpha: float = np.radians(85.0)
    spin_period: float = 60.0
    sample_rate: float = 32.5
    pointing_period: float = 3600.0
    spin_axis_rate: float = SUN_RATE
    lambda0: float = 0.0
    beta: float = 0.0
    precession_period: float = 0.5 * JULIAN_YEAR_S
    axis_motion: str = "stepped"
    mission_duration: float = JULIAN_YEAR_S
    detectors: tuple[Detector, ...] = field(default=DEFAULT_DETECTORS)

    def __post_init__(self) -> None:
        checks = [
            ("alpha", 0.0 < self.alpha < np.pi, "in (0, 180) deg"),
            ("spin_period", self.spin_period > 0, "> 0 s"),
            ("sample_rate", self.sample_rate > 0, "> 0 Hz"),
            ("pointing_period", self.pointing_period > 0, "> 0 s"),
            ("beta", 0.0 <= self.beta < 0.5 * np.pi, "in [0, 90) deg"),
            ("precession_period", self.precession_period > 0, "> 0 s"),
            ("mission_duration", self.mission_duration > 0, "> 0 s"),
            ("spin_axis_rate", True, "finite"),
            ("lambda0", True, "finite"),
        ]
        for name, ok, rule in checks:
            v = getattr(self, name)
            if not (np.isfinite(v) and ok):
                raise ValueError(f"PlanckScan.{name} = {v!r} is out of range: must be {rule}")
        if self.axis_motion not in AXIS_MOTIONS:
            raise ValueError(f"PlanckScan.axis_motion = {self.axis_motion!r}: must be one of {AXIS_MOTIONS}")
        dets = tuple(self.detectors)
        object.__setattr__(self, "detectors", dets)
        if not dets or not all(isinstance(d, Detector) for d in dets):
            raise ValueError("PlanckScan.detectors must be a non-empty sequence of Detector")
        names = [d.name for d in dets]
        if len(set(names)) != len(names):
            raise ValueError(f"PlanckScan.detectors: names must be unique, got {names}")
        if self.samples_per_period_float < 1.0:
            raise ValueError("PlanckScan: a pointing period must hold at least one sample")

    # ------------------------------------------------------------ time line
    @property
    def samples_per_spin_float(self) -> float:
        """f_s T_spin (1950 at 32.5 Hz and 60 s)."""
        return self.sample_rate * self.spin_period

    @property
    def samples_per_period_float(self) -> float:
        """f_s T_p."""
        return self.sample_rate * self.pointing_period

    @property
    def samples_per_spin(self) -> int | None:
        """Samples per spin when f_s T_spin is an integer, else None."""
        return whole_number(self.samples_per_spin_float)

    @property
    def samples_per_period(self) -> int | None:
        """Samples per pointing period when f_s T_p is an integer (117000 at 32.5 Hz and 1 h), else None."""
        return whole_number(self.samples_per_period_float)

    @property
    def spins_per_period(self) -> int | None:
        """Whole spins per pointing period when T_p / T_spin is an integer, else None."""
        return whole_number(self.pointing_period / self.spin_period)

    @property
    def phases_repeat(self) -> bool:
        """True when every spin of every period samples the same phases and the axis is held.

        Needs an integer number of samples per spin, an integer number of spins per
        period, and ``axis_motion == "stepped"``; then each period is one circle
        observed ``spins_per_period`` times (ring-set reuse is exact).
        """
        return (self.axis_motion == "stepped" and self.samples_per_spin is not None
                and self.spins_per_period is not None)

    @functools.cached_property
    def repeat_samples(self) -> int | None:
        """Samples m after which the sample phases repeat within every pointing period, or None.

        Stepped axis, phases that do not repeat every spin (else the spin itself repeats:
        :attr:`phases_repeat`), whole samples per period n_p, and the smallest q >= 1 with
        m = q f_s T_spin a whole number (to 1e-9) dividing n_p at least twice: 9753 (q = 5) at
        32.51 Hz and 1 h periods.  Every period then starts at phase 0 and is its first m
        samples repeated n_p / m times (:meth:`pointing` computes them once and copies them).
        None also when m > :data:`MAX_REPEAT_SAMPLES` (a copied repeat is held whole in memory).
        """
        n_p = self.samples_per_period
        if self.axis_motion != "stepped" or self.phases_repeat or n_p is None:
            return None
        nu = self.samples_per_spin_float
        for q in range(1, int(n_p // nu) + 1):
            m = whole_number(q * nu)
            if m is not None:  # the first whole m; its multiples divide n_p only if m does
                return m if (n_p % m == 0 and n_p // m >= 2 and m <= MAX_REPEAT_SAMPLES) else None
        return None

    @property
    def n_periods(self) -> int:
        """Number of pointing periods (the mission duration rounded up to whole periods)."""
        return max(1, int(math.ceil(self.mission_duration / self.pointing_period - 1e-9)))

    def period_first_sample(self, p) -> NDArray[np.int64]:
        """Index of the first sample of period(s) p: the smallest k with k / f_s >= p T_p.

        To 1e-6 of a sample (``docs/conventions.md``, "Time line"): when f_s T_p is not whole, the
        smallest k >= p f_s T_p - 1e-6, so that the round-off of that product cannot move a sample
        that falls on the boundary into the period before.
        """
        p = np.asarray(p, dtype=np.int64)
        npp = self.samples_per_period
        if npp is not None:
            return p * npp
        return np.ceil(p * self.samples_per_period_float - 1e-6).astype(np.int64)

    @property
    def n_samples(self) -> int:
        """Samples per detector over the mission."""
        return int(self.period_first_sample(self.n_periods))

    def period_start_time(self, p) -> NDArray[np.float64]:
        """Start time of period(s) p, seconds (p T_p)."""
        return np.asarray(p, dtype=np.float64) * self.pointing_period

    def times(self, k: NDArray[np.int64]) -> NDArray[np.float64]:
        """Time of samples k, seconds."""
        return np.asarray(k, dtype=np.float64) / self.sample_rate

    def spin_phase(self, k: NDArray[np.int64]) -> NDArray[np.float64]:
        """omega of samples k, radians in [0, 2 pi): :func:`~gsc_harmonic.scan.phase_pieces.spin_phase`
        with nu = f_s T_spin (exact integer arithmetic when nu is whole, split precision otherwise)."""
        return spin_phase(k, self.samples_per_spin_float)

    # ------------------------------------------------------------ spin axis
    def spin_axis_at(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Spin axis (ecliptic) at times t (seconds), shape t.shape + (3,), ignoring the stepping."""
        t = np.asarray(t, dtype=np.float64)
        f = anti_sun_direction(self.lambda0 + self.spin_axis_rate * t)
        return spin_axis(f, t, self.beta, self.precession_period)

    def period_spin_axes(self, periods: Sequence[int] | NDArray | range) -> NDArray[np.float64]:
        """Spin axis (ecliptic) of each period, evaluated at its start time, (n, 3)."""
        return self.spin_axis_at(self.period_start_time(np.asarray(periods, dtype=np.int64)))

    # ------------------------------------------------------------ reference frames
    def beam_frames_ecliptic(self, s: NDArray, omega: NDArray, detector: Detector) -> NDArray[np.float64]:
        """Beam frames (rows x_bf, y_bf, z_bf), ecliptic, (..., 3, 3), for spin axes s (..., 3) and phases omega (...).

        The frame construction of :mod:`gsc_harmonic.scan.frames` (docs/conventions.md #3-#5),
        sample by sample (the slow path).
        """
        s = np.asarray(s, dtype=np.float64)
        omega = np.asarray(omega, dtype=np.float64)
        s, omega = np.broadcast_arrays(s, omega[..., None])
        return beam_frames(telescope_frames(s, omega[..., 0], self.alpha), detector.beam_rotation())

    def beam_frames(self, k: NDArray[np.int64], detector: Detector, coord: str = "G") -> NDArray[np.float64]:
        """Beam frames (rows x_bf, y_bf, z_bf) of samples k, (n, 3, 3), galactic (or ``coord="E"``).

        Reference implementation (full 3x3 frames, ~10x slower than :meth:`pointing`).
        """
        k = np.asarray(k, dtype=np.int64)
        if self.axis_motion == "stepped":
            p = self.period_of_sample(k)
            s = self.spin_axis_at(self.period_start_time(p))
        else:
            s = self.spin_axis_at(self.times(k))
        return in_coord(self.beam_frames_ecliptic(s, self.spin_phase(k), detector), coord)

    def period_of_sample(self, k: NDArray[np.int64]) -> NDArray[np.int64]:
        """Pointing period holding sample(s) k."""
        k = np.asarray(k, dtype=np.int64)
        p = np.floor(k / self.samples_per_period_float).astype(np.int64)
        # guard the float division at period boundaries
        p = np.where(self.period_first_sample(p + 1) <= k, p + 1, p)
        p = np.where(self.period_first_sample(p) > k, p - 1, p)
        return p

    # ------------------------------------------------------------ fast pointing
    def period_quaternions(self, periods, detector: Detector) -> tuple[NDArray, NDArray]:
        """(A, B), each (n, 4) (w, x, y, z): q(omega) = cos(omega/2) A + sin(omega/2) B in period p (galactic).

        Computed in fixed blocks of :data:`_BLOCK` periods (cached), so that a period's
        coefficients are the same bits whichever chunk or batch asks for them (vectorised
        numpy reductions may round differently with the batch shape).
        """
        periods = np.atleast_1d(np.asarray(periods, dtype=np.int64))
        out = np.empty((len(periods), 2, 4))
        for blk in np.unique(periods // _BLOCK):
            sel = (periods // _BLOCK) == blk
            out[sel] = _block_quaternions(self, int(blk), detector)[periods[sel] - blk * _BLOCK]
        return out[:, 0], out[:, 1]

    def pointing(self, k0: int, k1: int, detector: Detector, *, nthreads: int = 1,
                 out: NDArray[np.float64] | None = None, pixel_nside: int | None = None,
                 pixel_out: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        """ducc0 pointing (theta, phi, psi), radians, galactic, of samples k0 <= k < k1: (k1 - k0, 3) float64.

        Stepped axis: the quaternion path per period (fast); when the phases repeat every
        spin, each period's circle is computed once and copied to its spins, and when they repeat every q spins
        (:attr:`repeat_samples`), each period's first q spins are (docs/conventions.md,
        "Planck-like scan").  Continuous axis:
        the same quaternion form with the axis's (A, B) interpolated between knots.  With
        ``pixel_nside`` and ``pixel_out`` (int64, (k1 - k0,)), also the RING pixel of
        each beam centre.  Angles and pixels come from the quaternions in one compiled pass
        (:mod:`~gsc_harmonic.scan.pointing_kernels`: ``quaternion_to_pointing``'s angles to ~1e-15 rad,
        ``healpy.ang2pix``'s pixels of them but where that rounding falls on a pixel edge).
        ``nthreads``: where the phases repeat, threads over the periods; where they do not, over
        contiguous shares of the pieces.  The bits do not depend on it.
        """
        k0, k1 = int(k0), int(k1)
        if not 0 <= k0 <= k1:
            raise ValueError(f"pointing: need 0 <= k0 <= k1, got {k0}, {k1}")
        n = k1 - k0
        if out is None:
            out = np.empty((n, 3), dtype=np.float64)
        elif out.shape != (n, 3) or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError(f"pointing: out must be a C-contiguous float64 array of shape {(n, 3)}")
        hb = None
        if pixel_nside is not None:
            import ducc0

            if pixel_out is None or pixel_out.shape != (n,) or pixel_out.dtype != np.int64:
                raise ValueError(f"pointing: pixel_out must be an int64 array of shape {(n,)}")
            hb = ducc0.healpix.Healpix_Base(int(pixel_nside), "RING")
        nside = 0 if hb is None else int(pixel_nside)
        if n == 0:
            return out
        nthreads = int(nthreads) if nthreads else (os.cpu_count() or 1)
        if self.axis_motion == "continuous":
            if self.knot_spacing * self.sample_rate < 4.0:  # knots as dense as samples: every frame exactly
                out[:] = frames_to_euler(self.beam_frames(np.arange(k0, k1), detector))
                if hb is not None:
                    hb.ang2pix(out[:, :2], out=pixel_out)
            else:
                self._pointing_knots(k0, k1, detector, nthreads, out, nside, pixel_out)
            return out
        p_first, p_last = (int(v) for v in self.period_of_sample(np.array([k0, k1 - 1])))
        periods = np.arange(p_first, p_last + 1)
        a, b = self.period_quaternions(periods, detector)
        bounds = self.period_first_sample(np.arange(p_first, p_last + 2))
        repeat = int(self.samples_per_spin) if self.phases_repeat else self.repeat_samples
        if repeat is not None:
            # every spin (or every q spins, :attr:`repeat_samples`) of a period repeats its first
            # ``repeat`` samples bit for bit: compute them once (the arithmetic of ring_pointing, or of
            # pointing_detectors on the period's first repeat) and copy them to the other repeats
            def period_work(i: int) -> None:
                lo, hi = max(int(bounds[i]), k0), min(int(bounds[i + 1]), k1)
                if hi <= lo:
                    return
                ring = np.empty((repeat, 3), dtype=np.float64)
                ring_pix = np.empty(repeat if nside else 0, dtype=np.int64)
                self._held_into([(int(bounds[i]), int(bounds[i]) + repeat, 0)], a[i:i + 1], b[i:i + 1], ring,
                                nside, ring_pix, 1)
                j0 = (lo - int(bounds[i])) % repeat
                tile_into(ring, j0, out[lo - k0:hi - k0])
                if hb is not None:
                    tile_into(ring_pix, j0, pixel_out[lo - k0:hi - k0])

            run_each(period_work, range(len(periods)), nthreads)
            return out
        segments = [(max(int(bounds[i]), k0), min(int(bounds[i + 1]), k1), max(int(bounds[i]), k0) - k0)
                    for i in range(len(periods))]
        self._held_into(segments, a, b, out, nside, pixel_out, nthreads)
        return out

    def _held_into(self, segments: Sequence[tuple[int, int, int]], a: NDArray[np.float64], b: NDArray[np.float64],
                   out: NDArray[np.float64], nside: int, pixel_out: NDArray[np.int64] | None, nthreads: int) -> None:
        """Compiled pointing of held-axis segments: samples lo <= k < hi of segment i into rows at, at + 1, ...

        Segment i = (lo, hi, at) lies in one period, whose (A, B) are a[i], b[i] (each (4,));
        q_k = cos(omega_k/2) A + sin(omega_k/2) B, with the piece grid, half-phases and quaternion
        products of :meth:`HalfPhase.held_piece`, then the angles and,
        with ``nside`` > 0, the RING pixels into ``pixel_out``
        (:func:`~gsc_harmonic.scan.pointing_kernels.held_pointing`), on ``nthreads`` threads.
        """
        half = self._half
        tab_c, tab_s = half.kernel_table
        rows, quats = [], []
        for i, (lo, hi, at) in enumerate(segments):
            for p0, p1 in piece_grid(int(lo), int(hi)):
                j0, qa, qb = half.held_piece(p0, p1, a[i], b[i])
                rows.append((j0, p1 - p0, int(at) + p0 - int(lo)))
                quats.append((qa, qb))
        if not rows:
            return
        table, ab = np.array(rows, dtype=np.int64), np.array(quats, dtype=np.float64)
        pix = pixel_out if nside > 0 else np.empty(0, dtype=np.int64)
        run_ranges(lambda p0, p1: held_pointing(table, ab, tab_c, tab_s, int(nside), out, pix, p0, p1), len(rows),
                   nthreads)

    # ------------------------------------------------------------ continuous axis
    @functools.cached_property
    def knot_spacing(self) -> float:
        """Seconds between the knots at which a continuously moving axis's (A, B) are computed exactly.

        In between, :meth:`pointing` interpolates A and B linearly (the pointing does not
        depend on the quaternion's norm).  The chord of a frame turning at Omega rad/s
        departs from the arc by ~(Omega dt)^2 / 16 rad, so dt = min(T_spin, 1.26e-5 / Omega)
        keeps it below 1e-11 rad, with Omega bounded by (|spin_axis_rate| + 2 pi sin(beta) /
        T_prec) / cos(beta) (the axis's speed; the frame's reference direction turns at most
        1 / cos(beta) faster).  60 s (one spin) for the default scan.
        """
        omega = abs(self.spin_axis_rate) + 2.0 * np.pi * math.sin(self.beta) / self.precession_period
        omega /= max(math.cos(self.beta), 1e-3)
        return float(self.spin_period if omega == 0.0 else min(self.spin_period, 1.26e-5 / omega))

    def _knot_quaternions(self, j0: int, j1: int, detector: Detector) -> NDArray[np.float64]:
        """(A, B) at knots j0 <= j <= j1, (n, 2, 4), in fixed cached blocks (same bits for any caller)."""
        out = np.empty((j1 - j0 + 1, 2, 4))
        nb = _KNOT_BLOCK
        for blk in range(j0 // nb, j1 // nb + 1):
            lo, hi = max(j0, blk * nb), min(j1, blk * nb + nb - 1)
            out[lo - j0:hi - j0 + 1] = _block_knot_quaternions(self, blk, detector)[lo - blk * nb:hi - blk * nb + 1]
        return out

    def _pointing_knots(self, k0: int, k1: int, detector: Detector, nthreads: int, out: NDArray,
                        nside: int, pixel_out: NDArray | None) -> None:
        """Continuous axis: q(t) = cos(omega/2) A(t) + sin(omega/2) B(t), A and B linear between knots."""
        dt = self.knot_spacing
        t_lo, t_hi = k0 / self.sample_rate, (k1 - 1) / self.sample_rate
        j0, j1 = int(math.floor(t_lo / dt)), int(math.floor(t_hi / dt)) + 1
        ab = self._knot_quaternions(j0, j1, detector)
        # q and -q are the same rotation: align each knot's sign with the segment's first knot
        # (depends on the two knots only, so any chunking gives the same bits)
        flip = np.where(np.einsum("ij,ij->i", ab[:-1, 0], ab[1:, 0]) < 0.0, -1.0, 1.0)
        # one contiguous row per (A or B, component)
        start = np.ascontiguousarray(ab[:-1].reshape(-1, 8).T)
        step = np.ascontiguousarray((ab[1:] * flip[:, None, None] - ab[:-1]).reshape(-1, 8).T)
        half = self._half
        tab_c, tab_s = half.kernel_table
        rows, rot = [], []
        for lo, hi in piece_grid(k0, k1):
            t0, ch, sh = half.kernel_piece(lo, hi)
            rows.append((lo, hi - lo, lo - k0, t0))
            rot.append((ch, sh))
        table, rot = np.array(rows, dtype=np.int64), np.array(rot, dtype=np.float64)
        pix = pixel_out if nside > 0 else np.empty(0, dtype=np.int64)
        per_sample = 1.0 / (float(self.sample_rate) * float(dt))  # knots per sample
        run_ranges(lambda p0, p1: knot_pointing(table, rot, tab_c, tab_s, start, step, j0, j1 - 1, per_sample,
                                                nside, out, pix, p0, p1), len(rows), nthreads)

    @functools.cached_property
    def _half(self) -> HalfPhase:
        """cos(omega/2), sin(omega/2) of the samples, and the held-axis pointing built on them."""
        return HalfPhase(self.samples_per_spin_float)

    def ring_pointing(self, periods, detector: Detector) -> NDArray[np.float64]:
        """Pointing of one spin per period, (n_periods, samples_per_spin, 3): the circle each period repeats.

        Only when :attr:`phases_repeat`; sample j of the circle is at omega = 2 pi j / samples_per_spin.
        """
        if not self.phases_repeat:
            raise ValueError("ring_pointing: the sample phases do not repeat (need integer samples per spin, "
                             "integer spins per period and a stepped spin axis)")
        periods = np.atleast_1d(np.asarray(periods, dtype=np.int64))
        nps = int(self.samples_per_spin)
        a, b = self.period_quaternions(periods, detector)
        first = self.period_first_sample(periods)  # whole spins: sample j of a circle has the table's phase j
        out = np.empty((len(periods), nps, 3), dtype=np.float64)
        # the arithmetic of :meth:`pointing`, so the same bits
        self._held_into([(int(f), int(f) + nps, i * nps) for i, f in enumerate(first)], a, b, out.reshape(-1, 3),
                        0, None, 1)
        return out

    # ------------------------------------------------------------ held circles (stepped axis)
    def pointing_detectors(self, ranges: Sequence[tuple[int, int]], detectors: Sequence[Detector], *,
                           out: NDArray[np.float64], pixel_nside: int, pixel_out: NDArray[np.int64],
                           nthreads: int = 1) -> None:
        """:meth:`pointing` and its pixels of sample ranges, for several detectors at once, stepped axis.

        ``ranges`` lists (lo, hi), lo <= k < hi, each inside one pointing period; ``out`` (n_det,
        n, 3) and ``pixel_out`` (n_det, n), n the ranges' total, get the ranges one after the other
        with what :meth:`pointing` gives each detector, bit for bit (the same piece grid, phases,
        quaternions and arithmetic), every sample computed: where the phases repeat every q spins
        (:attr:`repeat_samples`) that is :meth:`pointing` on a period's first repeat, which it copies
        to the others.  The pointing and pixels of the mission's resampled circles
        (``gsc_harmonic.pipeline.mission.circle_resampling``).
        """
        nd, n = len(detectors), int(sum(hi - lo for lo, hi in ranges))
        if self.axis_motion != "stepped":
            raise ValueError("pointing_detectors: the spin axis must be held per period (axis_motion = 'stepped')")
        if out.shape != (nd, n, 3) or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError(f"pointing_detectors: out must be a C-contiguous float64 array of shape {(nd, n, 3)}")
        if pixel_out.shape != (nd, n) or pixel_out.dtype != np.int64:
            raise ValueError(f"pointing_detectors: pixel_out must be an int64 array of shape {(nd, n)}")
        if n == 0:
            return
        lows = np.array([lo for lo, _ in ranges], dtype=np.int64)
        periods = self.period_of_sample(lows)
        if any(not 0 <= lo < hi <= self.period_first_sample(p + 1) for (lo, hi), p in zip(ranges, periods)):
            raise ValueError("pointing_detectors: each range must be non-empty and inside one period")
        segments, pos = [], 0
        for lo, hi in ranges:
            segments.append((int(lo), int(hi), pos))
            pos += int(hi) - int(lo)
        threads = int(nthreads) if nthreads else (os.cpu_count() or 1)
        for j, d in enumerate(detectors):
            a, b = self.period_quaternions(periods, d)
            self._held_into(segments, a, b, out[j], int(pixel_nside), pixel_out[j], threads)
