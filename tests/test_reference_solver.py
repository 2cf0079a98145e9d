"""The reference pattern's solver (beams.reference_response.solve_reference_parameters) on targets of its own.

The shipped parameters were solved once for the paper's targets (FWHM 33', D = 49.36 dBi, 0.5 / 0.1 / 1.0 %
in 1.2-2 / 2-5 / > 5 deg): tests/test_reference_pattern.py confirms that calibration.  Here the solver gets
other targets, and the solved pattern is measured with this file's own quadrature and half-power search (not
the package's integrated_response_table or half_power_radii), so what is tested is the solver.
"""
import dataclasses
import itertools

import numpy as np
import pytest

from gsc_harmonic.beams.reference import ReferencePattern, default_parameters
from gsc_harmonic.beams.reference_response import solve_reference_parameters

DEG = np.pi / 180.0
TARGETS = {"fwhm_arcmin": 31.0, "directivity_dbi": 49.6, "fraction_1p2_2": 0.004, "fraction_2_5": 0.0015,
               "fraction_ge_5": 0.012}
SOLVED = ("core_sigma", "pedestal_level", "ring_level", "near_skirt_level", "far_skirt_level")


def _band_integrals(pattern, edges_deg, n_phi=360, order=8):
    """Integral of J over theta bands [edges_i, edges_i+1] (deg), Gauss-Legendre in theta on 0.1-deg pieces
    below 5 deg and 1-deg pieces above, equispaced phi (exact for a smooth periodic integrand)."""
    x, w = np.polynomial.legendre.leggauss(order)
    phi = 2 * np.pi * np.arange(n_phi) / n_phi
    out = []
    for lo, hi in itertools.pairwise(edges_deg):
        step = 0.1 if hi <= 5.0 else 1.0
        cuts = np.linspace(lo, hi, round((hi - lo) / step) + 1) * DEG
        a, b = cuts[:-1, None], cuts[1:, None]
        th = (0.5 * (b - a) * x + 0.5 * (a + b)).ravel()
        wt = (0.5 * (b - a) * w).ravel() * np.sin(th)
        out.append(float(np.sum(wt * pattern.power(th[:, None], phi[None, :]).mean(axis=1)) * 2 * np.pi))
    return np.array(out)


def _fwhm_arcmin(pattern, n_phi=360):
    """Twice the azimuth-mean half-power radius, by bisection (60 halvings of [0, 2 deg])."""
    phi = 2 * np.pi * np.arange(n_phi) / n_phi
    half = 0.5 * float(pattern.power(0.0, 0.0))
    lo, hi = np.zeros(n_phi), np.full(n_phi, 2.0 * DEG)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        above = pattern.power(mid, phi) > half
        lo, hi = np.where(above, mid, lo), np.where(above, hi, mid)
    return 2 * float(np.mean(0.5 * (lo + hi))) / (DEG / 60)


@pytest.fixture(scope="module")
def solved():
    return solve_reference_parameters(**TARGETS)


def test_solver_hits_other_targets(solved):
    pat = ReferencePattern(solved)
    bands = _band_integrals(pat, [0.0, 1.2, 2.0, 5.0, 180.0])
    total = bands.sum()
    d_dbi = 10 * np.log10(4 * np.pi * float(pat.power(0.0, 0.0)) / total)
    # The solver iterates to xtol 1e-12 on its own quadrature; this file's quadrature and bisection reproduce
    # the shipped pattern's targets to 1e-15 (smooth integrand, 8 nodes per 0.1 / 1 deg), so 1e-6 relative on
    # the fractions, 1e-5 dB and 1e-4' leave room only for the solver's convergence.
    assert _fwhm_arcmin(pat) == pytest.approx(TARGETS["fwhm_arcmin"], abs=1e-4)
    assert d_dbi == pytest.approx(TARGETS["directivity_dbi"], abs=1e-5)
    for got, key in zip(bands[1:] / total, ("fraction_1p2_2", "fraction_2_5", "fraction_ge_5")):
        assert got == pytest.approx(TARGETS[key], rel=1e-6), key


def test_solver_changes_only_its_five_parameters(solved):
    base = default_parameters()
    for f in dataclasses.fields(base):
        if f.name in SOLVED:
            # other targets need other values: each of the five moved by > 1 % from the shipped solution
            assert abs(getattr(solved, f.name) / getattr(base, f.name) - 1) > 0.01, f.name
        else:
            assert getattr(solved, f.name) == getattr(base, f.name), f.name
