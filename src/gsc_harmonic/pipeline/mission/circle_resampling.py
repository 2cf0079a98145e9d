"""Resampled circles: each held circle interpolated once on a fine phase grid, then read at the time line's phases.

While the spin axis is held (``axis_motion = "stepped"``) a detector's beam frame in pointing
period p depends on the spin phase omega alone: R(omega) = R_s(-omega) R_0 (docs/conventions.md,
"Fast pointing").  Each region's signal over the whole period is therefore one periodic
function of the phase, G_r(t) = g_r(omega(t)), whatever the sample phases are.

**Band limit.**  G_r = sum_lmk s_lm b_lk D^l_mk(R) with the sky truncated at the region's lmax
(``HarmonicSettings.lmax``) and the beam at its kmax.  In a frame whose z axis is the spin axis,
D^l(R_s(-omega) R_0) = D^l(R_z(-omega)) D^l(R_0'), and D^l_mm'(R_z(-omega)) = delta_mm' e^{i m omega}
with |m| <= l <= lmax: g_r has Fourier modes |m| <= lmax_r only (kmax does not enter).  N >= 2 lmax + 1
uniform phases therefore determine g_r exactly, and no oversampling is needed: the samples go to
Fourier coefficients by one FFT (|m| <= lmax kept), and the coefficients to the time line's phases by a
type-2 non-uniform FFT (``ducc0.nufft``), which is exact band-limited (trigonometric) interpolation to
its accuracy epsilon.  N = ``ducc0.fft.good_size(2 lmax + 1)`` for the largest lmax of the regions
(768 for lmax = 383); one N serves every region, each keeping its own |m| <= lmax_r.

**Error** against the brute-force time line (every sample interpolated by the engine):

* ``ducc0.nufft`` at epsilon = :data:`CIRCLE_EPSILON` = 1e-6 errs by <= ~epsilon sum_m |c_m| <=
  epsilon sqrt(2 lmax + 1) max |g| (Cauchy-Schwarz and Parseval): <= 2.8e-5 of the circle's peak for
  lmax = 383 (measured: ~5e-8 of the peak on random coefficients);
* the engine's own interpolation error (its ``epsilon``) at the N phases is carried along by the
  truncated Fourier series, whose Lebesgue constant is ~(4 / pi^2) ln lmax + 1 ~ 3-4: the resampled
  circle errs by a few times the engine's error where the brute force errs by one.

With the engine's default epsilon = 1e-5 both stay below the stated target, |resampled - brute force|
<= 1e-4 of the region's peak |G| over the mission, checked by ``tests/test_circle_resampling.py`` for
every region, intensity and polarized.  Pixels and psi do not come from the circles: they are
computed sample by sample with the brute force's own arithmetic
(:meth:`~gsc_harmonic.scan.planck.PlanckScan.pointing_detectors`), so the hits equal the brute
force's.  A continuously moving axis has no held circle: it stays brute force.

**Phases that repeat after several spins.**  When q f_s T_spin is a whole number m for some q >= 1
and m divides the period's whole number of samples (:attr:`~gsc_harmonic.scan.planck.PlanckScan.repeat_samples`; at 32.51 Hz, 1950.6
samples per spin, q = 5, m = 9753, twelve times per hour), every period is its first m samples
repeated: their pointing, pixels and resampled values are computed once, then copied to the other
repeats (the maps add the repeats before binning, ``ChunkPlan.fold``) or, with neither TOD nor
pointing written, binned once with the repeats' weight, as a ring set (``ChunkPlan.compact``).
The brute force's pointing (:meth:`~gsc_harmonic.scan.planck.PlanckScan.pointing`) copies the same
first repeat, so the pixels and psi are the same bits (docs/conventions.md, "Fast pointing").
"""
from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass

import ducc0
import numpy as np
from numpy.typing import NDArray

from ...scan.planck import Detector, PlanckScan
from ...scan.quaternions import quaternion_to_pointing

__all__ = ["CIRCLE_EPSILON", "CIRCLE_METHODS", "NUFFT_METHOD", "ONE_PASS_METHOD", "CircleSpec", "circle_spec",
           "circle_pointing", "circle_coefficients",
           "CircleResampler", "resample_circles"]

#: accuracy asked of ``ducc0.nufft.u2nu`` (module docstring: <= 2.8e-5 of the peak at lmax = 383)
CIRCLE_EPSILON = 1e-6
#: the circles read by ``ducc0.nufft.u2nu`` (:class:`CircleResampler`)
NUFFT_METHOD = "ducc0.nufft.u2nu"
#: the circles on a 16x finer grid read by 6-point Lagrange interpolation (:mod:`.one_pass`)
ONE_PASS_METHOD = "fft_x16_lagrange6"
#: the ways of reading a circle at the samples' phases
CIRCLE_METHODS = (NUFFT_METHOD, ONE_PASS_METHOD)


@dataclass(frozen=True)
class CircleSpec:
    """How the held circles are sampled and resampled (the root attribute ``circle_resampling``).

    Attributes
    ----------
    n_phase : int
        Uniform phases per circle, N >= 2 lmax + 1.
    lmax : int
        Largest band limit of the regions (the circles' Fourier modes |m| <= lmax).
    epsilon : float
        ``ducc0.nufft`` accuracy.
    repeat : int or None
        Samples m after which the phases repeat within every period (``PlanckScan.repeat_samples``), or None.
    method : str
        How the circles are read at the samples' phases: :data:`NUFFT_METHOD` (``ducc0.nufft``, at
        ``epsilon``), or :data:`ONE_PASS_METHOD` (a 16x finer grid and 6-point Lagrange
        interpolation, the one-pass bin stage of maps-only missions whose phases never repeat).
    """

    n_phase: int
    lmax: int
    epsilon: float = CIRCLE_EPSILON
    repeat: int | None = None
    method: str = NUFFT_METHOD

    def __post_init__(self) -> None:
        if int(self.lmax) != self.lmax or self.lmax < 0:
            raise ValueError(f"CircleSpec.lmax = {self.lmax!r}: must be an integer >= 0")
        if int(self.n_phase) != self.n_phase or self.n_phase < 2 * self.lmax + 1:
            raise ValueError(f"CircleSpec.n_phase = {self.n_phase!r}: must be an integer >= 2 lmax + 1 = "
                             f"{2 * self.lmax + 1}")
        if not (2e-13 < self.epsilon <= 1e-1):
            raise ValueError(f"CircleSpec.epsilon = {self.epsilon!r}: must be in (2e-13, 0.1]")
        if self.repeat is not None and (int(self.repeat) != self.repeat or self.repeat < 1):
            raise ValueError(f"CircleSpec.repeat = {self.repeat!r}: must be None or an integer >= 1")
        if self.method not in CIRCLE_METHODS:
            raise ValueError(f"CircleSpec.method = {self.method!r}: must be one of {CIRCLE_METHODS}")

    def attr(self) -> str:
        """JSON text of the root attribute ``circle_resampling`` (docs/file_formats.md)."""
        return json.dumps({"n_phase": int(self.n_phase), "lmax": int(self.lmax), "epsilon": float(self.epsilon),
                           "method": self.method, "repeat_samples": self.repeat}, sort_keys=True)


def circle_spec(lmax: int, epsilon: float = CIRCLE_EPSILON, repeat: int | None = None,
                method: str = NUFFT_METHOD) -> CircleSpec:
    """The :class:`CircleSpec` of regions whose largest band limit is ``lmax``: N = good_size(2 lmax + 1)."""
    return CircleSpec(n_phase=int(ducc0.fft.good_size(2 * int(lmax) + 1)), lmax=int(lmax), epsilon=float(epsilon),
                      repeat=repeat, method=method)


def circle_pointing(scan: PlanckScan, periods: Sequence[int] | NDArray, detector: Detector,
                    n_phase: int) -> NDArray[np.float64]:
    """ducc0 pointing of each period's held circle at ``n_phase`` uniform phases, (n_periods, n_phase, 3).

    Point j is at omega_j = 2 pi j / n_phase (radians): q = cos(omega/2) A + sin(omega/2) B with
    the period's (A, B) (:meth:`~gsc_harmonic.scan.planck.PlanckScan.period_quaternions`), the
    quaternion form of every sample's pointing.  Stepped axis only.
    """
    if scan.axis_motion != "stepped":
        raise ValueError("circle_pointing: the spin axis must be held per period (axis_motion = 'stepped')")
    periods = np.atleast_1d(np.asarray(periods, dtype=np.int64))
    n = int(n_phase)
    half = (np.pi / n) * np.arange(n)  # omega_j / 2
    c, s = np.cos(half), np.sin(half)
    a, b = scan.period_quaternions(periods, detector)
    out = np.empty((len(periods), n, 3), dtype=np.float64)
    for i in range(len(periods)):
        quaternion_to_pointing(*(c * a[i, j] + s * b[i, j] for j in range(4)), out=out[i])
    return out


def circle_coefficients(circles: NDArray, lmax: Sequence[int], nthreads: int = 1) -> NDArray[np.complex128]:
    """Fourier coefficients c_m, |m| <= max(lmax), of circles sampled at N uniform phases.

    ``circles`` (F, N) real or complex, sample j at omega = 2 pi j / N; row f keeps |m| <= lmax[f]
    (its band limit) and has zeros beyond.  Returns (F, 2 L + 1), L = max(lmax), in FFT order
    (m = 0 ... L, then -L ... -1), so that g(omega) = sum_m c_m e^{i m omega}.
    """
    circles = np.asarray(circles)
    n = circles.shape[-1]
    lm = np.asarray(lmax, dtype=np.int64)
    top = int(lm.max())
    if 2 * top + 1 > n:
        raise ValueError(f"circle_coefficients: {n} phases cannot hold |m| <= {top} (need >= {2 * top + 1})")
    spec = ducc0.fft.c2c(circles.astype(np.complex128, copy=False), axes=(circles.ndim - 1,), forward=True,
                         inorm=2, nthreads=int(nthreads))
    grid = np.zeros(circles.shape[:-1] + (2 * top + 1,), dtype=np.complex128)
    for f, L in enumerate(lm):
        grid[f, :L + 1] = spec[f, :L + 1]
        if L:
            grid[f, 2 * top + 1 - L:] = spec[f, n - L:]
    return grid


class CircleResampler:
    """Band-limited values of real circles at ``phases + shift``, for many shifts: one ``ducc0.nufft`` plan.

    A held circle's time line in pointing period p samples the phases 2 pi frac(k / nu) of its
    samples k = k_p ... k_p + n - 1, i.e. the fixed phases omega_j = 2 pi frac(j / nu) of j = 0 ... n - 1
    shifted by delta_p = 2 pi frac(k_p / nu).  A shift is a factor e^{i m delta} on the Fourier
    coefficients (g(omega + delta) = sum_m c_m e^{i m delta} e^{i m omega}), so one plan on the
    fixed phases serves every period: the points are sorted and their kernel set up once per
    mission instead of once per period.

    Parameters
    ----------
    phases : ndarray, shape (n,)
        The fixed phases, radians (any real values; periodic in 2 pi).
    top : int
        The largest band limit of the circles to come, max(lmax).
    epsilon : float
        ``ducc0.nufft`` accuracy.
    nthreads : int
        Threads of the FFTs and the plan.
    """

    def __init__(self, phases: NDArray[np.float64], top: int, *, epsilon: float = CIRCLE_EPSILON,
                 nthreads: int = 1) -> None:
        self.phases = np.ascontiguousarray(phases, dtype=np.float64)
        self.top, self.epsilon, self.nthreads = int(top), float(epsilon), int(nthreads)
        # m of the coefficients in FFT order (circle_coefficients): 0 ... top, then -top ... -1
        self._m = np.concatenate([np.arange(self.top + 1), np.arange(-self.top, 0)]).astype(np.float64)
        self._plan = None
        if self.phases.size:
            self._plan = ducc0.nufft.plan(nu2u=False, coord=self.phases[:, None], grid_shape=(2 * self.top + 1,),
                                          epsilon=self.epsilon, nthreads=self.nthreads, fft_order=True)

    def __call__(self, circles: NDArray[np.float64], lmax: Sequence[int], shift: float = 0.0,
                 n: int | None = None, out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """(F, n): circles (F, N) sampled at 2 pi j / N, band-limited at ``lmax[f]`` (max = ``top``), at
        ``phases[:n] + shift`` (radians; ``n`` default all the phases)."""
        circles = np.asarray(circles, dtype=np.float64)
        nf = circles.shape[0]
        lm = np.asarray(lmax, dtype=np.int64)
        if lm.shape != (nf,):
            raise ValueError(f"CircleResampler: {nf} circles but {lm.size} band limits")
        if nf and int(lm.max()) != self.top:
            raise ValueError(f"CircleResampler: planned for a band limit of {self.top}, got lmax {lm.tolist()}")
        n = self.phases.size if n is None else int(n)
        if not 0 <= n <= self.phases.size:
            raise ValueError(f"CircleResampler: n = {n} outside [0, {self.phases.size}]")
        if out is None:
            out = np.empty((nf, n), dtype=np.float64)
        if n == 0 or nf == 0:
            return out
        npair = -(-nf // 2)
        packed = np.zeros((npair, circles.shape[1]), dtype=np.complex128)
        packed.real = circles[0::2]
        packed.imag[:nf // 2] = circles[1::2]
        pair_l = np.maximum(lm[0::2], np.append(lm[1::2], 0)[:npair])
        grid = circle_coefficients(packed, pair_l, self.nthreads)
        if shift:
            grid *= np.exp(1j * self._m * float(shift))
        vals = self._plan.u2nu(grid=grid, forward=False)  # e^{+i m omega}
        out[0::2] = vals.real[:, :n]
        out[1::2] = vals.imag[:nf // 2, :n]
        return out


def resample_circles(circles: NDArray[np.float64], lmax: Sequence[int], phases: NDArray[np.float64], *,
                     epsilon: float = CIRCLE_EPSILON, nthreads: int = 1,
                     out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """Band-limited values of real circles at arbitrary phases: (F, n).

    Parameters
    ----------
    circles : ndarray, shape (F, N)
        F real periodic functions sampled at omega_j = 2 pi j / N (e.g. a period's G_r per
        detector and region), each band-limited at ``lmax[f]`` (N >= 2 max(lmax) + 1).
    lmax : sequence of int, length F
        Band limits.
    phases : ndarray, shape (n,)
        Where to evaluate them, radians (any real values; periodic in 2 pi).
    epsilon : float
        ``ducc0.nufft.u2nu`` accuracy.
    nthreads : int
        Threads of the FFTs.
    out : ndarray, shape (F, n), optional
        Filled and returned.

    Two real functions travel as one complex one (g1 + i g2: its coefficients are c1 + i c2, and
    the transform of each is real), so F functions cost ceil(F / 2) transforms, one
    ``ducc0.nufft`` plan for all of them (:class:`CircleResampler` with no shift).
    """
    lm = np.asarray(lmax, dtype=np.int64)
    top = int(lm.max()) if lm.size else 0
    return CircleResampler(np.asarray(phases, dtype=np.float64).ravel(), top, epsilon=epsilon,
                           nthreads=nthreads)(circles, lmax, out=out)
