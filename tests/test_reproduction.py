"""The paper's headline results (docs/reproduction.md) on the paper's case, from real runs at alpha = 80 and 90 deg.

The runs are the paper's 180 x 180 scan with the reference pattern and the
synthetic Galaxy; lmax/kmax are the planner's choice for 1e-3 of each region's
peak (gsc-harmonic plan), cheaper than the defaults.  Verdicts
(gsc_harmonic.analysis.reproduction): a paper value "~X" agrees within a factor
sqrt(2), so that a factor-2 error in our number leaves the window; inequalities
and ranges as stated.  Where we differ from the paper the table says so: the rows
that differ are pinned here, so a change of verdict must be looked at (and
docs/reproduction.md updated).
"""
from types import SimpleNamespace

import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.analysis.reproduction import (
    BAND_1P2_5_DEG2,
    estimate_inputs,
    level_above_area,
    noise_above_from,
    paper_comparison,
    simple_estimates,
)
from gsc_harmonic.analysis.spectra import observed
from gsc_harmonic.beams.reference import SPILLOVER_2A_WINDOW, ReferencePattern
from gsc_harmonic.beams.reference_response import integrate_window
from gsc_harmonic.config import apply_overrides, load_config
from gsc_harmonic.pipeline.paper_run import build_sky, simulate

CHEAP = ["engine.lmax=[292,260,158]", "engine.kmax=[0,1,34]"]

#: Rows where our runs differ from the paper (docs/reproduction.md, "Differences and their causes").
DIFFERS = {
    "Fourier: white noise (1 receiver) above GSC at every m >=",
    "Fourier: white noise (1 receiver) / GSC at m ~ 10 (amplitude)",
    "Fourier: white noise (4 receivers) above GSC at every m >=",
}


@pytest.fixture(scope="module")
def cfg():
    return apply_overrides(load_config(None), CHEAP)


@pytest.fixture(scope="module")
def paper_run(cfg):
    return simulate(cfg)


@pytest.fixture(scope="module")
def run_90(cfg):
    return simulate(apply_overrides(cfg, ["scan.alpha_deg=90.0"]))


@pytest.fixture(scope="module")
def rows(paper_run, run_90):
    return {r.quantity: r for r in paper_comparison(paper_run, run_90)}


def test_paper_statements_and_the_documented_differences(rows):
    gsc = rows["GSC peak (intermediate + far stream)"].ours
    far = rows["far-pattern peak"].ours
    assert 15 / np.sqrt(2) <= gsc <= 15 * np.sqrt(2)  # paper ~15 muK; measured 13.6
    assert 4 / np.sqrt(2) <= far <= 4 * np.sqrt(2)  # paper ~4 muK; measured 3.70
    # m ~ 3: our median circle has the GSC below the 1-receiver noise from m = 1 on (GSC / noise 0.16, 0.49 at
    # m = 1, 2), and at 0.98 of the 4-receiver noise at m = 2: both differ from "m >~ 3"
    assert rows["Fourier: white noise (1 receiver) above GSC at every m >="].ours == 1
    assert rows["Fourier: white noise (4 receivers) above GSC at every m >="].ours == 1
    # m ~ 10: 16 (1 receiver) is outside 10 x/ sqrt(2); 8 (4 receivers, half the noise) inside
    assert rows["Fourier: white noise (4 receivers) / GSC at m ~ 10 (amplitude)"].ours == pytest.approx(
        rows["Fourier: white noise (1 receiver) / GSC at m ~ 10 (amplitude)"].ours / 2, rel=1e-12)
    differ = {q for q, r in rows.items() if not r.agree}
    assert differ == DIFFERS, [(rows[q].quantity, rows[q].paper, rows[q].ours) for q in differ ^ DIFFERS]


def test_alpha_90_row_compares_two_different_scans(paper_run, run_90, rows):
    row = rows["alpha = 90 vs 80 deg: largest relative change of the GSC and far peaks"]
    # "no significant change": peaks within 10 % (measured 0.06 %) ...
    assert row.agree and 0.0 <= row.ours < 0.1
    # ... of two really different scans: the beam centres differ, and the far maps differ pixel by pixel by
    # several % rms (measured 3.8 %), so the row does not pass by comparing a run with itself
    assert np.max(np.abs(run_90.pointing[..., 0] - paper_run.pointing[..., 0])) > np.radians(5.0)
    a, b = paper_run.maps["far"], run_90.maps["far"]
    both = observed(a) & observed(b)
    assert np.sqrt(np.mean((a[both] - b[both]) ** 2) / np.mean(a[both] ** 2)) > 0.01


def _scaled(products, factor):
    """The run with every stream and map multiplied by ``factor`` (a deliberate normalisation error)."""
    maps = {k: np.where(observed(m), factor * m, m) for k, m in products.maps.items()}
    return SimpleNamespace(signals={k: factor * v for k, v in products.signals.items()}, maps=maps,
                           nside=products.nside)


@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_a_factor_two_leaves_the_windows(paper_run, factor):
    rows = {r.quantity: r for r in paper_comparison(_scaled(paper_run, factor))}
    for q in ("GSC peak (intermediate + far stream)", "far-pattern peak",
              "Fourier: white noise (4 receivers) / GSC at m ~ 10 (amplitude)"):
        assert not rows[q].agree, (q, rows[q].ours)


def test_noise_above_from_hand_cases():
    noise = np.ones(6)
    assert noise_above_from(np.array([9.0, 5.0, 3.0, 0.5, 0.2, 0.1]), noise) == 3
    assert noise_above_from(np.array([9.0, 0.5, 0.4, 0.5, 0.2, 0.1]), noise) == 1  # below from m = 1: not "m ~ 3"
    assert noise_above_from(np.array([9.0, 0.5, 0.4, 2.0, 0.2, 0.1]), noise) == 4  # a later mode above counts


def test_level_above_area_reads_the_sorted_map():
    m = np.arange(hp.nside2npix(8), dtype=np.float64)  # 768 pixels of 53.7 deg^2
    pix = 4 * np.pi * np.degrees(1.0) ** 2 / m.size
    assert level_above_area(m, pix) == m.size - 1
    assert level_above_area(m, 10 * pix) == m.size - 10
    with pytest.raises(ValueError, match="area"):
        level_above_area(m, 0.1 * pix)
    assert BAND_1P2_5_DEG2 == pytest.approx(np.pi * (5.0 ** 2 - 1.2 ** 2), rel=2e-3)  # flat-sky annulus, 74 deg^2


def test_estimates_with_the_papers_inputs_give_the_papers_numbers():
    # Our reading of Sect. 2.3: the paper's own fractions (0.6 %, 0.15 % in 2a, 1 %) and levels (1.5 mK on
    # ~73 deg^2, minimum 0.05 mK) give its ~10, ~2, few (~4) and ~0.5 muK: 9, 2.25, 4.5, 0.5 muK.
    fractions = {"intermediate": 0.006, "far": 0.010, "2a": 0.0015}
    inputs = {"high_K": 1.5e-3, "min_K": 0.05e-3, "median_K": 0.1e-3, "annulus_at_max_K": 1.5e-3,
              "high_area_deg2": 73.0}
    est = simple_estimates(fractions, inputs)
    assert [r.ours for r in est] == pytest.approx([9.0, 2.25, 4.5, 0.5], rel=1e-12)
    assert all(r.agree for r in est)
    # twice the sky level (a wrong factor) leaves every window
    est2 = simple_estimates(fractions, {**inputs, "high_K": 3e-3, "min_K": 0.1e-3})
    assert not any(r.agree for r in est2)


def test_simple_estimates_from_our_sky_against_the_simulation(cfg, paper_run):
    inputs = estimate_inputs(build_sky(cfg.sky))
    fr = dict(paper_run.fractions)
    fr["2a"] = integrate_window(ReferencePattern(), *SPILLOVER_2A_WINDOW) / paper_run.norm
    est = {r.quantity: r for r in simple_estimates(fr, inputs, paper_run.signals)}
    assert all(r.agree for r in est.values()), [(r.quantity, r.ours) for r in est.values() if not r.agree]
    sig = paper_run.signals
    # Sect. 2.3's estimates are orders of magnitude: within sqrt(2) of the simulated peaks
    # (measured 9.36 vs 10.2 muK for 1.2-5 deg, 3.90 vs 3.70 muK for the far pattern)
    e_int = est["estimate: 1.2-5 deg peak, f(1.2-5) x T_high"].ours
    assert e_int / np.sqrt(2) <= np.max(sig["intermediate"]) * 1e6 <= e_int * np.sqrt(2)
    e_far = est["estimate: far-pattern peak, 2 f(2a) x T_high"].ours
    assert e_far / np.sqrt(2) <= np.max(sig["far"]) * 1e6 <= e_far * np.sqrt(2)
    # J >= 0, so a region's stream lies between f_r x min(sky) and f_r x max(sky); the 0.1 % allows the
    # band limit's ringing (the far stream's minimum is 0.72 muK, the bound 0.47 muK)
    for name in ("intermediate", "far"):
        assert np.min(sig[name]) >= (1 - 1e-3) * fr[name] * inputs["min_K"]
        assert np.max(sig[name]) <= fr[name] * inputs["max_K"]
    # Averaged over all orientations a region's stream is exactly f_r x the sky mean (the absolute normalisation
    # of docs/conventions.md #11).  The scan's samples crowd toward the ecliptic poles, where the sky is below
    # its mean: measured -1.2 % (far) and -2.7 % (1.2-5 deg); 5 % allowed.
    for name in ("intermediate", "far"):
        assert np.mean(sig[name]) == pytest.approx(fr[name] * inputs["mean_K"], rel=0.05)
