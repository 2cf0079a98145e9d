"""Reference 30 GHz pattern: every target of beams.reference.REFERENCE_TARGETS re-measured from the model.

Most of these tests confirm a calibration, not a prediction: the stand-in pattern was built to meet the
paper's numbers.  D = 49.36 dBi, FWHM = 33' and the 0.5 / 0.6 / 1.0 % band fractions were solved for
(solve_reference_parameters; the solver itself is tested on other targets in tests/test_reference_solver.py),
and the 2a / 1a levels, the -90 dB backlobe and the cross-polar ranges were set by hand to meet their
targets.  The tests say so in their names or comments; docs/reproduction.md lists which agreements with
the paper are built in this way.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gsc_harmonic.beams.analytic import GaussianPattern, PatternFromFunction
from gsc_harmonic.beams.base import Pattern
from gsc_harmonic.beams.reference import (REFERENCE_POL_TARGETS, REFERENCE_TARGETS, ReferenceParameters,
                                          ReferencePattern)
from gsc_harmonic.beams.reference_response import (cross_polar_properties, integrate_window,
                                                   integrated_response_table, reference_properties)
from gsc_harmonic.beams.stokes import ludwig3_stokes, ludwig3_to_local

DEG = np.pi / 180.0


@pytest.fixture(scope="module")
def pattern() -> ReferencePattern:
    return ReferencePattern()


@pytest.fixture(scope="module")
def props(pattern) -> dict:
    return reference_properties(pattern)


def _check(name: str, value: float) -> None:
    t = REFERENCE_TARGETS[name]
    if "value" in t:
        assert abs(value - t["value"]) <= t["tol"], f"{name} = {value} not within {t['tol']} of {t['value']}"
    elif "range" in t:
        lo, hi = t["range"]
        assert lo <= value <= hi, f"{name} = {value} outside [{lo}, {hi}]"
    else:
        assert value <= t["max"], f"{name} = {value} above {t['max']}"


@pytest.mark.parametrize("name", sorted(REFERENCE_TARGETS))
def test_calibrated_reference_meets_target(props, name):
    # Calibration check (built in, not a prediction): the five solved targets and the hand-set ones.
    # Tolerances (REFERENCE_TARGETS): D within 0.1 dB, FWHM within 1', band
    # fractions within 10 % of the paper's round numbers, 2a in the quoted
    # 0.1-0.2 %, 2a peak -60 +- 2 dB at theta 90 +- 5 deg, 1a peak -60 +- 3 dB,
    # nothing above -90 dB beyond 110 deg.
    _check(name, props[name])


def test_calibration_solved_targets_are_tight(props):
    # Calibration check of the shipped solution (the solver on other targets: tests/test_reference_solver.py).
    # The five solved quantities were solved to ~1e-12; any drift means the
    # hard-coded parameters and the model no longer match (re-solve).
    assert props["directivity_dbi"] == pytest.approx(49.36, abs=1e-6)
    assert props["fwhm_arcmin"] == pytest.approx(33.0, abs=1e-6)
    assert props["fraction_1p2_2"] == pytest.approx(0.005, abs=1e-9)
    assert props["fraction_1p2_5"] == pytest.approx(0.006, abs=1e-9)
    assert props["fraction_ge_5"] == pytest.approx(0.010, abs=1e-9)


def test_reference_structure(pattern, props):
    assert isinstance(pattern, Pattern)
    assert pattern.theta_min == 0.0 and pattern.theta_max == np.pi and pattern.theta_breaks.size == 0
    # main beam peak on axis and mildly elliptical (so k != 0 harmonics exist)
    assert 1.05 < props["fwhm_major_arcmin"] / props["fwhm_minor_arcmin"] < 1.3
    # 2a centred near phi = 0 (toward x_bf); 1a at theta ~ 30 deg, phi = 180 deg
    assert abs(props["spillover_2a_phi_deg"]) <= 5.0
    assert abs(props["spillover_1a_theta_deg"] - 30.0) <= 3.0
    # 2a is tens of degrees wide: above -66 dB over > 20 deg in theta and in phi
    j0 = float(pattern.power(0.0, 0.0))
    th = np.radians(np.arange(60.0, 120.0, 0.5))
    cut_t = 10 * np.log10(pattern.power(th, 0.0) / j0)
    assert np.ptp(th[cut_t > -66.0]) > 20 * DEG
    ph = np.radians(np.arange(-60.0, 60.0, 0.5))
    cut_p = 10 * np.log10(pattern.power(88 * DEG, ph) / j0)
    assert np.ptp(ph[cut_p > -66.0]) > 20 * DEG
    # 2a and 1a stand out from the pattern around them (forward hemisphere)
    assert props["spillover_2a_peak_db"] - 10 * np.log10(pattern.power(88 * DEG, 180 * DEG) / j0) > 20.0
    assert props["spillover_1a_peak_db"] - 10 * np.log10(pattern.power(30 * DEG, 90 * DEG) / j0) > 5.0
    # shields: backward hemisphere far below the features (>= 30 dB under 2a)
    assert props["max_db_beyond_110"] < props["spillover_2a_peak_db"] - 30.0
    # not mirror-symmetric in y_bf (needed to test the psi convention)
    a = pattern.power(22 * DEG, 300 * DEG)
    b = pattern.power(22 * DEG, 60 * DEG)
    assert a / b > 2.0  # shield lobe at phi = 300 deg, none at 60 deg


def test_reference_positive_smooth_deterministic(pattern):
    th = np.linspace(0.0, np.pi, 721)
    ph = np.linspace(0.0, 2 * np.pi, 361)
    j = pattern.power(th[:, None], ph[None, :])
    assert np.all(np.isfinite(j)) and np.all(j > 0)
    # peak on axis; continuity across phi = 0 / 2 pi and at the pole
    assert np.argmax(j) // j.shape[1] == 0
    np.testing.assert_allclose(j[:, 0], j[:, -1], rtol=1e-12)
    assert np.ptp(pattern.power(1e-9, ph)) < 1e-12
    np.testing.assert_array_equal(j, ReferencePattern().power(th[:, None], ph[None, :]))
    comps = pattern.components(th[:, None], ph[None, :])
    np.testing.assert_allclose(sum(comps.values()), j, rtol=1e-14)


def test_response_table_on_gaussian():
    g = GaussianPattern(np.radians(1.0))
    tab = integrated_response_table(g, [g.fwhm_rad / 2, 3 * g.fwhm_rad])
    assert tab.total == pytest.approx(g.solid_angle(), rel=1e-11)
    assert tab.fractions.sum() == pytest.approx(1.0, abs=1e-14)
    # fraction inside the half-power radius: 1 - exp(-ln 2) = 1/2 (flat sky, to O(sigma^2))
    assert tab.fractions[0] == pytest.approx(0.5, rel=1e-4)
    assert tab.fraction_between(0.0, 3 * g.fwhm_rad) == pytest.approx(tab.fractions[0] + tab.fractions[1])
    # partial-azimuth windows add up
    half = integrate_window(g, 0.0, np.pi, -0.5, np.pi - 0.5)
    assert 2 * half == pytest.approx(tab.total, rel=1e-11)
    with pytest.raises(ValueError):
        integrated_response_table(g, [0.1, 0.05])


def _bilinear(pattern: Pattern, dtheta: float, dphi: float) -> PatternFromFunction:
    """Pattern sampled on theta = k dtheta (0..pi), phi = j dphi and bilinearly interpolated."""
    tg = np.linspace(0.0, np.pi, int(round(np.pi / dtheta)) + 1)
    pg = np.arange(0.0, 2 * np.pi - 1e-9, dphi)
    grid = pattern.power(tg[:, None], pg[None, :])
    grid = np.concatenate([grid, grid[:, :1]], axis=1)  # periodic column at 2 pi

    def fn(theta, phi):
        ti = np.clip(np.searchsorted(tg, theta, side="right") - 1, 0, tg.size - 2)
        pi = np.clip((phi // dphi).astype(int), 0, pg.size - 1)
        u = (theta - tg[ti]) / dtheta
        v = (phi - pi * dphi) / dphi
        return ((1 - u) * (1 - v) * grid[ti, pi] + u * (1 - v) * grid[ti + 1, pi]
                + (1 - u) * v * grid[ti, pi + 1] + u * v * grid[ti + 1, pi + 1])

    return PatternFromFunction(fn, "bilinear", theta_breaks=tg)


@pytest.mark.parametrize(
    "dtheta_deg, lo_deg, hi_deg",
    [(0.5, 5.0, 180.0),     # far.cut grid, far region
     (0.5, 60.0, 120.0),    # far.cut grid, around 2a
     (0.1, 1.2, 5.0),       # intermediate.cut grid, intermediate region
     (0.1, 1.2, 2.0)],
)
def test_reference_survives_grid_sampling(pattern, dtheta_deg, lo_deg, hi_deg):
    # GRASP cuts of the paper: dphi' = 10 deg; bilinear resampling must keep
    # the region's integrated response within 5 %.
    samp = _bilinear(pattern, dtheta_deg * DEG, 10 * DEG)
    exact = integrate_window(pattern, lo_deg * DEG, hi_deg * DEG)
    approx = integrate_window(samp, lo_deg * DEG, hi_deg * DEG)
    assert approx / exact == pytest.approx(1.0, abs=0.05)


def test_parameters_validated():
    with pytest.raises(ValueError):
        ReferenceParameters(core_sigma=0.003, pedestal_level=1.5)
    with pytest.raises(ValueError):
        ReferencePattern(dataclasses.replace(ReferencePattern().params, core_sigma=0.0))


@pytest.fixture(scope="module")
def pol_props(pattern) -> dict:
    return cross_polar_properties(pattern)


@pytest.mark.parametrize("name", sorted(REFERENCE_POL_TARGETS))
def test_reference_meets_polarization_target(pol_props, name):
    """Calibration check: the cross-polar parameters were set by hand to land in these ranges."""
    lo, hi = REFERENCE_POL_TARGETS[name]["range"]
    assert lo <= pol_props[name] <= hi, (name, pol_props[name])


def test_reference_polarization_structure(pattern, pol_props):
    # main beam nearly co-polar, sidelobes partly polarized; U3 and V (phase structure) present in every region
    assert pol_props["cross_to_co_main"] < 0.01
    for region in ("main", "intermediate", "far"):
        assert pol_props[f"U3_over_I_{region}"] > 0.01, region
        assert pol_props[f"V_over_I_{region}"] > 1e-3, region
    # the fields: |co|^2 + |cx|^2 = J, and the Stokes are the fields' Ludwig-3 Stokes turned to the local basis
    th, ph = np.meshgrid(np.radians(np.linspace(0, 180, 91)), np.radians(np.arange(0, 360, 7.5)), indexing="ij")
    co, cx = pattern.fields(th, ph)
    J = pattern.power(th, ph)
    np.testing.assert_allclose(abs(co) ** 2 + abs(cx) ** 2, J, rtol=1e-13)
    s = pattern.stokes(th, ph)
    assert np.array_equal(s[0], J)
    l3 = ludwig3_stokes(co, cx)
    np.testing.assert_allclose(np.stack(ludwig3_to_local(l3[1], l3[2], ph)), s[1:3], rtol=0, atol=1e-14)
    assert pattern.polarized and np.all(np.abs(pattern.cross_ratio(th, ph)) < 1)


def test_cross_polar_parameters_validated():
    with pytest.raises(ValueError, match="cross-polar ratio"):
        ReferenceParameters(xpol_side_fraction=0.96)  # 0.065 e^-1/2 + sqrt(0.96) > 1
    with pytest.raises(ValueError, match="cross-polar ratio"):
        ReferenceParameters(xpol_main_level=-0.1)
    with pytest.raises(ValueError):
        ReferenceParameters(xpol_side_rise=0.0)
