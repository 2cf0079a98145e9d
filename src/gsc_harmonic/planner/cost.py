"""Cost model of one ``ducc0.totalconvolve.Interpolator``: its memory and its set-up and interpolation time.

* **Memory**: the interpolator's data cube, ``Npsi x Ntheta x Nphi`` real values
  of the chosen precision.  The shape comes from ``ConvolverPlan`` built with the
  same (lmax, kmax, npoints, epsilon, nthreads) the engine passes to the
  ``Interpolator`` (ducc0 picks its oversampling from the ``npoints`` hint), so
  it is the size ducc0 will allocate, computed without allocating it.  The
  a_lm / b_lk arrays the engine holds are added (:func:`predict_memory`).
* **Time**: set-up and interpolation times from a linear model (:class:`Rates`)
  fitted to measured timings (:func:`~gsc_harmonic.planner.calibration.measure_rates`;
  the defaults :data:`DEFAULT_RATES` and :data:`MISSION_RATES` were measured with
  ``validate/calibrate_planner.py``, see docs/mission.md).  Times scale as
  1 / nthreads from the calibration's thread count (an approximation).

The whole run's memory (pointing, streams, maps and these interpolators together) is
:func:`gsc_harmonic.planner.memory.run_memory`'s, which takes the cube and a_lm bytes from
:func:`predict_memory`.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import ducc0
import healpy as hp

__all__ = ["Rates", "DEFAULT_RATES", "MISSION_RATES", "cube_shape", "predict_memory", "predict_times"]


@dataclass(frozen=True)
class Rates:
    """Linear cost model of one interpolator, fitted by :func:`~gsc_harmonic.planner.calibration.measure_rates`.

    set-up [s] = setup_s + setup_s_per_sht * (kmax + 1) (lmax + 1)^2 Ntheta + setup_s_per_cube * Ncube
    interpol [s / sample] = interp_s + interp_s_per_kernel * w^3 + interp_s_per_log2cube * log2(Ncube / 2^20)^+

    with ``Ncube = Npsi Ntheta Nphi`` (ConvolverPlan) and ``w = ceil(log10(1 / epsilon)) + 1`` a proxy
    for the kernel support.  The times hold for ``nthreads`` threads and scale as 1 / threads.

    Parameters
    ----------
    setup_s : float
        Constant set-up time, s.
    setup_s_per_sht : float
        Set-up time per unit of the SHT feature ``(kmax + 1) (lmax + 1)^2 Ntheta``, s.
    setup_s_per_cube : float
        Set-up time per cube value, s.
    interp_s : float
        Constant interpolation time per sample, s.
    interp_s_per_kernel : float
        Interpolation time per sample and unit of ``w^3``, s.
    interp_s_per_log2cube : float
        Interpolation time per sample and unit of ``log2(Ncube / 2^20)`` (cache misses), s.
    nthreads : int
        Threads the times were measured with.
    machine, date : str
        Where and when they were measured (printed by the plan).
    ordering : str
        Pointing order they were measured on: ``"rings"`` or ``"mission"``.
    """

    setup_s: float
    setup_s_per_sht: float
    setup_s_per_cube: float
    interp_s: float
    interp_s_per_kernel: float
    interp_s_per_log2cube: float
    nthreads: int
    machine: str = ""
    date: str = ""
    ordering: str = "rings"


#: Default cost model, for the paper's rings.  Fitted by
#: :func:`~gsc_harmonic.planner.calibration.measure_rates` (default sizes, best of 2, 1e6 scan-ordered
#: samples per call, float64, nthreads = 2); measured with validate/calibrate_planner.py --rates
#: (see docs/mission.md, Planning, for where and when).
DEFAULT_RATES = Rates(
    setup_s=0.0, setup_s_per_sht=1.221e-10, setup_s_per_cube=1.613e-08,
    interp_s=5.240e-08, interp_s_per_kernel=1.367e-10, interp_s_per_log2cube=1.019e-08,
    nthreads=2, machine="2-core x86_64 VM, ducc0 0.42.0", date="2026-12-12")

#: Cost model of a planck-preset mission, whose time line repeats each circle for a pointing period,
#: so that the interpolation stays in cache and costs less per sample than on the paper's rings.
#: Fitted by :func:`~gsc_harmonic.planner.calibration.measure_rates` with ``ordering="mission"`` and
#: a year's ``npoints`` hint (1.0257e9); measured with validate/calibrate_planner.py --rates-mission
#: (see docs/mission.md, Planning).
MISSION_RATES = Rates(
    setup_s=0.0, setup_s_per_sht=0.0, setup_s_per_cube=8.635e-09,
    interp_s=3.593e-08, interp_s_per_kernel=4.989e-11, interp_s_per_log2cube=1.672e-10,
    nthreads=2, machine="2-core x86_64 VM, ducc0 0.42.0", date="2026-12-12", ordering="mission")


def _kernel_w(epsilon: float) -> int:
    """Kernel-support proxy ``ceil(log10(1 / epsilon)) + 1`` (points per axis)."""
    return int(math.ceil(-math.log10(float(epsilon)))) + 1


def _threads(nthreads: int) -> int:
    """Threads actually used: ``nthreads``, or all cores for 0."""
    return int(nthreads) if int(nthreads) > 0 else (os.cpu_count() or 1)


def cube_shape(lmax: int, kmax: int, epsilon: float, precision: str = "float64", npoints: int | None = None,
               nthreads: int = 0) -> tuple[int, int, int]:
    """Shape of the cube an Interpolator with these arguments allocates (nothing is allocated).

    Parameters
    ----------
    lmax, kmax : int
        Band limit and azimuthal band limit.
    epsilon : float
        Requested relative accuracy.
    precision : {"float64", "float32"}
        Interpolator precision.
    npoints : int, optional
        The ``npoints`` hint the engine passes (None: ducc0's default 1e9).
    nthreads : int
        Threads (0 = all cores).

    Returns
    -------
    tuple of int
        (Npsi, Ntheta, Nphi), from ``ducc0.totalconvolve.ConvolverPlan``.
    """
    cls = ducc0.totalconvolve.ConvolverPlan if precision == "float64" else ducc0.totalconvolve.ConvolverPlan_f
    p = cls(lmax=int(lmax), kmax=int(kmax), npoints=int(npoints) if npoints else 10**9, epsilon=float(epsilon),
            nthreads=int(nthreads))
    return int(p.Npsi()), int(p.Ntheta()), int(p.Nphi())


def predict_memory(lmax: int, kmax: int, epsilon: float, precision: str = "float64", npoints: int | None = None,
                   nthreads: int = 0) -> tuple[int, int]:
    """Memory of one region's interpolator.

    The cube is ``Npsi x Ntheta x Nphi`` values of 8 (float64) or 4 (float32) bytes.  The a_lm part
    counts the complex128 sky a_lm and b_lk the engine keeps plus their copies in the
    interpolator's precision made while it is built.

    Parameters
    ----------
    lmax, kmax, epsilon, precision, npoints, nthreads
        As for :func:`cube_shape`.

    Returns
    -------
    tuple of int
        (cube bytes, a_lm bytes).
    """
    npsi, nth, nph = cube_shape(lmax, kmax, epsilon, precision, npoints, nthreads)
    item = 8 if precision == "float64" else 4
    n_alm = hp.Alm.getsize(int(lmax)) + hp.Alm.getsize(int(lmax), int(kmax))
    return npsi * nth * nph * item, n_alm * (16 + 2 * item)


def predict_times(lmax: int, kmax: int, epsilon: float, n_samples: int, precision: str = "float64",
                  npoints: int | None = None, nthreads: int = 0, rates: Rates | None = None) -> tuple[float, float]:
    """Predicted times of one region's interpolator, from the cost model ``rates``.

    Parameters
    ----------
    lmax, kmax, epsilon, precision, npoints, nthreads
        As for :func:`cube_shape`.
    n_samples : int
        Samples to interpolate.
    rates : Rates, optional
        Cost model (default :data:`DEFAULT_RATES`).

    Returns
    -------
    tuple of float
        (set-up time, interpolation time of ``n_samples``), s.
    """
    r = DEFAULT_RATES if rates is None else rates
    npsi, nth, nph = cube_shape(lmax, kmax, epsilon, precision, npoints, nthreads)
    f_setup, f_interp = _features(lmax, kmax, epsilon, npsi, nth, nph)
    scale = r.nthreads / _threads(nthreads)
    setup = (r.setup_s + r.setup_s_per_sht * f_setup[1] + r.setup_s_per_cube * f_setup[2]) * scale
    per_sample = r.interp_s + r.interp_s_per_kernel * f_interp[1] + r.interp_s_per_log2cube * f_interp[2]
    return float(setup), float(per_sample * int(n_samples) * scale)


def _features(lmax: int, kmax: int, epsilon: float, npsi: int, nth: int,
              nph: int) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Regressors of the set-up and interpolation models (:class:`Rates`), in coefficient order."""
    ncube = float(npsi) * nth * nph
    f_setup = (1.0, (kmax + 1.0) * (lmax + 1.0) ** 2 * nth, ncube)
    f_interp = (1.0, float(_kernel_w(epsilon)) ** 3, max(0.0, math.log2(ncube / 2.0 ** 20)))
    return f_setup, f_interp
