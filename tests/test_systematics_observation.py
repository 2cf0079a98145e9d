"""systematics.observation and the destriping run's bookkeeping, checked against hand numbers and identities.

Small, fast cases (a 24 x 30 scan, CMB at lmax 15): what ``observe`` bins, with which pixels and which
sign of the difference; ``auto_nside`` where the 1.3-step rule and the smaller of the two steps matter;
the CMB realisation's unit; ``map_rms``; the destriping configuration's time axis and validation.
"""
import math

import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.conventions import frames_to_euler
from gsc_harmonic.convolve.harmonic import HarmonicEngine
from gsc_harmonic.beams.regions import Region
from gsc_harmonic.models.cmb import cmb_cl
from gsc_harmonic.sky.random import gaussian_alm
from gsc_harmonic.systematics.beam_distortion import DistortionConfig
from gsc_harmonic.systematics.destriping_experiment import DestripingConfig, DestripingResult
from gsc_harmonic.systematics.observation import auto_nside, cmb_sky, map_rms, observe

TINY = DistortionConfig(n_spin=24, n_samples=30, lmax=15, kmax=4, seed=5, axis_ratio=1.3)


@pytest.fixture(scope="module")
def tiny():
    sky = cmb_sky(TINY.lmax, TINY.seed, TINY.cmb_model)
    geom, pats, st = TINY.geometry(), TINY.patterns(), TINY.settings()
    nside = 4
    # 7 rings per chunk: 24 = 3 x 7 + 3, so the last chunk is a partial one
    obs = observe(geom, sky, pats, st, nside, keep_tod=True, chunk_samples=7 * TINY.n_samples)
    return sky, geom, pats, st, nside, obs


def test_auto_nside_hand_values():
    # nside = 2^floor(log2(sqrt(pi/3) / (1.3 step))), step = 2 pi / min(n_spin, n_samples).
    # 200 x 200: sqrt(pi/3) / (1.3 x 2 pi / 200) = 25.05 -> 16 (without the 1.3: 32.6 -> 32; rounding
    # log2 = 4.65 instead of flooring it: 32)
    assert auto_nside(200, 200) == 16
    # the coarser of the two steps sets it: 4320 samples on 360 circles is a 1 deg scan (32), not 5' (512)
    assert auto_nside(4320, 360) == 32 and auto_nside(360, 4320) == 32
    # the rule itself: the chosen pixels are >= 1.3 steps wide, twice as many would not be
    for ns, nt in ((200, 200), (90, 90), (1000, 700), (4320, 4320)):
        step, nside = 2 * math.pi / min(ns, nt), auto_nside(ns, nt)
        width = math.sqrt(4 * math.pi / 12) / nside
        assert width >= 1.3 * step > width / 2, (ns, nt, nside)


def test_observe_bins_every_sample_once_with_its_own_pixel(tiny):
    sky, geom, pats, st, nside, obs = tiny
    n = TINY.n_spin * TINY.n_samples
    assert obs.hits.sum() == n  # every ring, the partial last chunk included
    ptg = frames_to_euler(geom.beam_frames(coord="G"))
    np.testing.assert_array_equal(obs.pixels, hp.ang2pix(nside, ptg[..., 0], ptg[..., 1]))
    # the streams are each pattern's own full-sphere convolution of the whole scan at once (no chunking);
    # same engine and pointing, so equal to rounding (1e-12 of the CMB rms)
    for name, p in pats.items():
        ref = HarmonicEngine(sky, [Region(name, p, 0.0, math.pi)], st, npoints=n).convolve_pointing(ptg)[name]
        np.testing.assert_allclose(obs.tod[name], ref, rtol=0, atol=1e-12 * np.std(ref))
        # the map is the hit-weighted mean of the stream per pixel (binning written out with bincount)
        s = np.bincount(obs.pixels.ravel(), weights=obs.tod[name].ravel(), minlength=12 * nside ** 2)
        seen = obs.hits > 0
        np.testing.assert_allclose(obs.maps[name][seen], s[seen] / obs.hits[seen], rtol=1e-12, atol=0)


def test_observe_difference_is_second_minus_first(tiny):
    # maps["difference"] co-adds (second pattern - first) with the same pixels: binning is linear, so it is
    # the elliptical map minus the symmetric one, to rounding (the difference is ~1e-4 of the maps here, so
    # 1e-6 of it is far above rounding of the ~1e-5 K maps); the opposite sign would be off by 2x its size
    *_, obs = tiny
    first, second = list(obs.tod)
    assert (first, second) == ("symmetric", "elliptical")
    seen = obs.hits > 0
    want = obs.maps[second][seen] - obs.maps[first][seen]
    assert np.max(np.abs(want)) > 0
    np.testing.assert_allclose(obs.maps["difference"][seen], want, rtol=0, atol=1e-6 * np.max(np.abs(want)))


def test_cmb_sky_is_in_antenna_temperature():
    # the same seed drawn from the K_CMB spectrum: a_lm differ by dT_RJ / dT_CMB = x^2 e^x / (e^x - 1)^2 at
    # 30 GHz, x = h nu / k T0 (T0 = 2.7255 K, SI constants written out): 0.97707 (gaussian_alm is linear in
    # sqrt(C_l)); a sky in K_CMB would give a ratio of 1
    h, k = 6.62607015e-34, 1.380649e-23
    x = h * 30e9 / (k * 2.7255)
    g = x ** 2 * math.exp(x) / math.expm1(x) ** 2
    assert g == pytest.approx(0.97707, abs=1e-5)
    sky = cmb_sky(31, 4)
    _, cl_cmb = cmb_cl("scdm_n0.9", 31, units="K_CMB")
    ref = gaussian_alm(cl_cmb, np.random.default_rng(4))
    sel = np.abs(ref) > 0
    np.testing.assert_allclose(sky.alm(31)[sel] / ref[sel], g, rtol=1e-9)


def test_map_rms_removes_the_mean_of_the_observed_pixels():
    # observed values 1 and 3 (mean 2): rms about the mean is exactly 1; UNSEEN pixels ignored
    m = np.full(12, hp.UNSEEN)
    m[[0, 5]] = 1.0
    m[[2, 7]] = 3.0
    assert map_rms(m) == pytest.approx(1.0, rel=1e-15)


def test_destriping_time_axis_and_validation():
    cfg = DestripingConfig(beam=DistortionConfig(n_spin=10, n_samples=12, lmax=15))
    g = cfg.geometry()
    # 10 circles of one 3600 s ring each, 60 s spins (module docstring)
    assert g.mission_duration == pytest.approx(10 * 3600.0, rel=1e-15)
    assert g.spin_period == pytest.approx(60.0, rel=1e-15)
    assert cfg.simulated_time_s == pytest.approx(36000.0, rel=1e-15)
    # one spin per ring is a whole number of spins (the smallest allowed); half a spin is not
    assert DestripingConfig(ring_dwell_s=60.0).ring_dwell_s == 60.0
    with pytest.raises(ValueError, match="whole number"):
        DestripingConfig(ring_dwell_s=30.0)


def test_low_ell_ratio_range_is_inclusive():
    # C_l of "raw" = 2 x white except l = 10 (10 x): the mean over 2..10 inclusive is (8 x 2 + 10) / 9 x white
    ell = np.arange(16)
    white = np.ones(16)
    raw = 2.0 * white
    raw[10] = 10.0
    res = DestripingResult(config=DestripingConfig(), nside=4, maps={}, hits=np.zeros(1, dtype=np.int64), ell=ell,
                           cl={"raw": raw, "white": white}, mission_scale=1.0, sigma_circle=1.0, diagnostics={},
                           timings={})
    assert res.low_ell_ratio("raw") == pytest.approx(26.0 / 9.0, rel=1e-14)
    assert res.low_ell_ratio("raw", (10, 10)) == pytest.approx(10.0, rel=1e-14)
