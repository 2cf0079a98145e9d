"""Main-beam distortion (paper Fig. 10) and destriping with the elliptical beam (Fig. 11).

Small runs: 2 deg steps (180 x 180 samples), CMB band-limited at lmax 127,
maps at the automatic nside (16).  The paper's case is 5' steps (4320 x 4320,
nside 512: ``validate/compare_systematics.py --paper-resolution``).
"""
import healpy as hp
import numpy as np
import pytest
from scipy.special import gammaln, ive

from gsc_harmonic.analysis.spectra import observed
from gsc_harmonic.beams.expand import region_beam_alm
from gsc_harmonic.beams.regions import Region
from gsc_harmonic.sky.base import Sky
from gsc_harmonic.systematics.beam_distortion import (
    DistortionConfig,
    _band_fill,
    simulate_distortion,
)
from gsc_harmonic.systematics.destriping_experiment import (
    DestripingConfig,
    simulate_destriping,
)
from gsc_harmonic.systematics.observation import auto_nside, cmb_sky, observe

SMALL = DistortionConfig(n_spin=180, n_samples=180, lmax=127, kmax=8, seed=7)


@pytest.fixture(scope="module")
def sky():
    return cmb_sky(SMALL.lmax, SMALL.seed, SMALL.cmb_model)


@pytest.fixture(scope="module")
def runs(sky):
    return {r: simulate_distortion(DistortionConfig(**{**SMALL.__dict__, "axis_ratio": r}), sky=sky)
            for r in (1.0, 1.1, 1.2, 1.3)}


def test_auto_nside_covers_the_band():
    # pixels >= 1.3 steps: 5' -> 512 (6.9' pixels), 1 deg -> 32, 2 deg -> 16
    assert auto_nside(4320, 4320) == 512
    assert auto_nside(360, 360) == 32
    assert auto_nside(180, 180) == 16


def test_every_pixel_of_the_band_is_hit(runs):
    assert runs[1.3].nside == 16
    assert runs[1.3].band_fill == 1.0


def test_round_beam_gives_no_difference(runs):
    res = runs[1.0]
    # r = 1 is the same pattern (same b_lk): the difference is zero to rounding, far below 1e-6 of the CMB rms
    assert res.rms_symmetric > 10e-6  # a CMB map of tens of muK
    assert res.rms_difference <= 1e-6 * res.rms_symmetric
    seen = observed(res.maps["difference"])
    assert np.max(np.abs(res.maps["difference"][seen])) <= 1e-6 * res.rms_symmetric


def _elliptical_gaussian_b(ell, sigma: float, r: float, k: int) -> np.ndarray:
    """|b_lk| sqrt(4 pi / (2l + 1)) / integral J of the elliptical Gaussian of beams.analytic, for even k >= 0.

    b_lk = integral J Y*_lk dOmega (docs/conventions.md #10).  Near the axis Y_lk = sqrt((2l+1)/4pi) d^l_k0(theta)
    e^(ik phi) with |d^l_k0| ~ J_k(L theta), L^2 = l(l+1), so b_lk is the k-th azimuthal harmonic of the flat-sky
    Fourier transform of J, 2 pi sigma_a sigma_b exp(-L^2 [sigma_a^2 cos^2 phi_L + sigma_b^2 sin^2 phi_L] / 2)
    = 2 pi sigma^2 exp(-a - z cos 2 phi_L), a = L^2 sigma^2 (r + 1/r) / 4, z = L^2 sigma^2 (r - 1/r) / 4, whose
    k-th harmonic is (-1)^(k/2) e^-a I_(k/2)(z).  The factor sqrt((l+k)! / (l-k)!) / L^k makes the leading small-theta
    term exact (d^l_k0 ~ sqrt((l+k)!/(l-k)!) theta^k / (2^k k!), not (L theta)^k / (2^k k!)): for k = 2 it is
    sqrt(1 - 2 / (l(l+1))), 0.82 at l = 2.  What is left is O(sigma^2) ~ 1e-5.
    """
    ell = np.asarray(ell, dtype=np.float64)
    out = np.zeros_like(ell)
    ok = ell >= k
    lk = ell[ok]
    l2 = lk * (lk + 1.0) * sigma ** 2
    a, z = l2 * (r + 1.0 / r) / 4.0, l2 * (r - 1.0 / r) / 4.0
    exact = np.exp(0.5 * (gammaln(lk + k + 1) - gammaln(lk - k + 1)) - 0.5 * k * np.log(lk * (lk + 1.0))) if k else 1.0
    out[ok] = exact * ive(k // 2, z) * np.exp(z - a)  # ive(n, z) = I_n(z) e^-z
    return out


@pytest.fixture(scope="module")
def streams_r13(sky):
    cfg = DistortionConfig(**{**SMALL.__dict__, "axis_ratio": 1.3})
    obs = observe(cfg.geometry(), sky, cfg.patterns(), cfg.settings(), cfg.output_nside(), keep_tod=True)
    return cfg, obs.tod["symmetric"], obs.tod["elliptical"]


@pytest.mark.parametrize("k", [0, 2, 4])
def test_elliptical_beam_coefficients_are_the_analytic_ones(k):
    # The project's expansion (beams.expand) of the r = 1.3 beam against the closed form above, for the axis
    # ratio as stated: 1e-4 of |b_lk| covers the O(sigma^2) ~ 1e-5 of the flat-sky form (measured 3e-7, 5e-6,
    # 3e-5 for k = 0, 2, 4).  Beams whose axes were r^2 (or sigma_a = sigma r) would be off by ~100 % at k = 2.
    cfg = DistortionConfig(**{**SMALL.__dict__, "axis_ratio": 1.3})
    lmax = cfg.lmax
    blm, integral = region_beam_alm(Region("elliptical", cfg.patterns()["elliptical"], 0.0, np.pi), lmax, 4)
    ell = np.arange(max(k, 1), lmax + 1)
    ours = np.abs(blm[hp.Alm.getidx(lmax, ell, k)]) * np.sqrt(4 * np.pi / (2 * ell + 1)) / integral
    sigma = cfg.fwhm_rad / np.sqrt(8 * np.log(2))
    np.testing.assert_allclose(ours, _elliptical_gaussian_b(ell, sigma, 1.3, k), rtol=1e-4, atol=0)


def test_added_noise_matches_the_first_order_prediction(sky, streams_r13):
    # What is measured: the rms over all samples of the stream difference (elliptical - symmetric) over that of
    # the symmetric stream.  Each sample is G = sum_lmk s_lm D^l_mk(R) b_lk / N (docs/conventions.md #10-#11,
    # N = integral J), so with B_lk = b_lk sqrt(4 pi / (2l+1)) / N and an isotropic sky of power C_l, at EVERY
    # orientation R (D^l is unitary, so the scan's psi distribution drops out)
    #     <G^2> = sum_l (2l+1)/(4 pi) C_l sum_k |B_lk|^2.
    # The difference beam has B_l,+-2 = B^ell_l2 (first order in eps = r - 1; |B_l,-2| = |B_l2| for a real beam)
    # and O(eps^2) in B_l0 and B_l,+-4, hence, first order,
    #     rms(diff) / rms(sym) = sqrt( sum_l (2l+1) C_l 2 |B^ell_l2|^2 / sum_l (2l+1) C_l B_l^2 ),
    # B_l = exp(-l(l+1) sigma^2 / 2).  C_l is this realisation's sum_m |a_lm|^2 / (2l+1) (the model's C_l gives
    # 6.39e-3: one realisation's cosmic variance at l <= 127, where the difference (weight ~l^4) and the CMB rms
    # sample different l, moves the ratio by 5 %).  Measured 6.740e-3; first order 6.636e-3 (-1.5 %: the
    # neglected k = 0, +-4 terms), with |k| <= 4 6.740e-3.  Tolerances: first order 5 % (the 1.5 % above plus the
    # samples' uneven sky coverage, < 1 %: 0.6 % on the symmetric rms alone); with |k| <= 4 1 %.  Beam axes
    # sigma r, sigma / r (an r -> r^2 bug) give 1.45e-2; b_lk of k > 0 wrong by sqrt(2) give 9.4e-3.
    cfg, sym, ell_stream = streams_r13
    measured = np.std(ell_stream - sym) / np.std(sym)
    lmax = cfg.lmax
    ell = np.arange(lmax + 1)
    cl = hp.alm2cl(sky.alm(lmax))
    sigma = cfg.fwhm_rad / np.sqrt(8 * np.log(2))
    r = cfg.axis_ratio
    w = (2 * ell + 1) * cl
    b_sym = np.exp(-0.5 * ell * (ell + 1) * sigma ** 2)
    signal = np.sum(w * b_sym ** 2)
    b2 = _elliptical_gaussian_b(ell, sigma, r, 2)
    first = np.sqrt(np.sum(w * 2 * b2 ** 2) / signal)
    d0 = _elliptical_gaussian_b(ell, sigma, r, 0) - b_sym
    b4 = _elliptical_gaussian_b(ell, sigma, r, 4)
    full = np.sqrt(np.sum(w * (d0 ** 2 + 2 * b2 ** 2 + 2 * b4 ** 2)) / signal)
    assert measured == pytest.approx(first, rel=0.05)
    assert measured == pytest.approx(full, rel=0.01)


def test_elliptical_beam_adds_noise(runs, streams_r13):
    # The maps (what the paper quotes): binning into 3.7-degree pixels (nside 16) averages each pixel's samples,
    # which lowers the difference, whose power sits at l ~ 100-127 (weight l^4 C_l), more than the CMB map, whose
    # rms comes from lower l: the map ratio (measured 3.06e-3) is below the stream ratio of the test above
    # (6.74e-3, predicted analytically there), by a factor 0.45.  Bounds 1/3 ... 1 of the stream ratio: the binning
    # lowers the difference more than the CMB, and by less than a factor 3 at this nside.  These bounds are loose;
    # the size of the added noise is pinned through the streams, against the analytic prediction above.
    res = runs[1.3]
    _, sym, ell_stream = streams_r13
    stream_ratio = np.std(ell_stream - sym) / np.std(sym)
    map_ratio = res.rms_difference / res.rms_symmetric
    assert stream_ratio / 3 < map_ratio < stream_ratio
    assert np.all(np.isfinite(res.cl_difference)) and np.all(res.cl_difference[2:] > 0)


def test_added_noise_is_linear_in_ellipticity(runs):
    # With x = theta cos(phi), y = theta sin(phi), the elliptical Gaussian of sigma_a = sigma sqrt(r),
    # sigma_b = sigma / sqrt(r) is
    #   J = exp(-theta^2 / 2 sigma^2 [ (r + 1/r)/2 + (1/r - r)/2 cos 2 phi ])
    #     = J_0 [1 + eps theta^2 / (2 sigma^2) cos 2 phi + O(eps^2)],   r = 1 + eps,
    # since (r + 1/r)/2 = 1 + O(eps^2) and (1/r - r)/2 = -eps + O(eps^2); its integral, 2 pi sigma_a sigma_b
    # (flat sky), does not depend on r.  The convolution is linear in the beam, so the difference stream is
    # eps times the response to a fixed k = +-2 beam, plus O(eps^2): rms(r = 1.2) / rms(r = 1.1) = 2 (1 + O(eps)).
    # (The exact first-order coefficients (1/r - r)/2 give 0.3667 / 0.1909 = 1.92.)
    ratio = runs[1.2].rms_difference / runs[1.1].rms_difference
    assert ratio == pytest.approx(2.0, rel=0.2)


def test_monopole_and_dipole_skies_do_not_see_the_ellipticity():
    # A monopole: both streams are the sky value (each beam is normalised by its own integral).
    # A dipole: a k = +-2 beam component cannot couple to ell = 1 (|k| <= ell); what is left is the
    # O(eps^2) change of b_1 ~ sigma^2 (r + 1/r - 2) / 4 ~ 1e-7 of the dipole.
    lmax = 31
    cfg = DistortionConfig(n_spin=90, n_samples=90, lmax=lmax, axis_ratio=1.3)
    for ell, amp in ((0, 1.0), (1, 3.4e-3)):
        alm = np.zeros(hp.Alm.getsize(lmax), dtype=np.complex128)
        alm[hp.Alm.getidx(lmax, ell, 0)] = amp * np.sqrt(4 * np.pi / (2 * ell + 1))
        res = simulate_distortion(cfg, sky=Sky(alm=alm))
        seen = observed(res.maps["difference"])
        assert np.max(np.abs(res.maps["difference"][seen])) <= 1e-6 * amp


def test_destriping_brings_1_over_f_down_to_white():
    # 4 deg steps (90 circles of one hour each), paper-era noise (f_knee = 46 mHz, slope -1), CMB sky seen by
    # the r = 1.3 beam.  Residual after destriping at low ell: offset-estimation noise and the 1/f power at the
    # first spin harmonics, (f_knee / f_spin) / m = 2.8 / m of the white level, so "close to white" means
    # within ~2 in delta T; the raw map has the per-circle offsets: >> white.
    cfg = DestripingConfig(beam=DistortionConfig(n_spin=90, n_samples=90, lmax=63, seed=3), noise_seed=11)
    res = simulate_destriping(cfg)
    assert res.nside == 8
    for fit in res.diagnostics.values():
        assert fit["converged"] and fit["n_components"] == 1
    lo = (4, 15)
    assert np.sqrt(res.low_ell_ratio("raw", lo)) > 5.0
    assert np.sqrt(res.low_ell_ratio("destriped", lo)) < 2.0
    assert np.sqrt(res.low_ell_ratio("destriped, noise only", lo)) < 2.0
    # the white reference is the run's own white noise: sigma_circle = NET sqrt(f_s) / sqrt(60 spins)
    assert res.sigma_circle == pytest.approx(232e-6 * np.sqrt(90 / 60.0) / np.sqrt(60.0), rel=1e-12)
    assert res.mission_scale == pytest.approx(90 * 3600.0 / (365.25 * 86400.0), rel=1e-12)


def test_config_validation():
    with pytest.raises(ValueError, match="axis_ratio"):
        DistortionConfig(axis_ratio=0.0)
    with pytest.raises(ValueError, match="nside"):
        DistortionConfig(nside=33)
    with pytest.raises(ValueError, match="whole number"):
        DestripingConfig(ring_dwell_s=90.0)


def test_config_defaults_are_the_documented_ones():
    """Module and observation docstrings: FWHM 30', r = 1.3 (paper), alpha = 90 deg, theta_B = 2.8 deg,
    phi_B = 45 deg, 360 x 360; the paper's Fig. 10 case 4320 x 4320 at lmax 1024, maps at nside 512."""
    c = DistortionConfig()
    assert (c.n_spin, c.n_samples, c.axis_ratio, c.orientation_rad) == (360, 360, 1.3, 0.0)
    # exact degree/arcmin conversions: 1e-12 rad of rounding at most
    np.testing.assert_allclose([c.alpha, c.theta_b, c.phi_b, c.fwhm_rad],
                               np.radians([90.0, 2.8, 45.0, 0.5]), rtol=1e-12)
    p = DistortionConfig.paper()
    assert (p.n_spin, p.n_samples, p.lmax, p.output_nside()) == (4320, 4320, 1024, 512)


def test_patterns_have_the_configured_widths_and_orientation():
    """Half power at fwhm/2 for the symmetric beam; for the elliptical one at fwhm sqrt(r)/2 along x_bf (the major
    axis at orientation 0) and fwhm/(2 sqrt(r)) along y_bf: J = exp(-ln 2) on the flat-sky axes (closed form)."""
    c = DistortionConfig(axis_ratio=1.44)
    pats = c.patterns()
    h = 0.5 * c.fwhm_rad
    # exp(-ln 2) evaluated in floating point: 1e-12
    np.testing.assert_allclose(pats["symmetric"].power(np.array([h, h]), np.array([0.0, 0.5 * np.pi])), 0.5,
                               rtol=1e-12)
    ell = pats["elliptical"].power(np.array([h * 1.2, h / 1.2]), np.array([0.0, 0.5 * np.pi]))
    np.testing.assert_allclose(ell, 0.5, rtol=1e-12)


def test_band_fill_counts_the_hit_pixels_of_the_reached_ecliptic_band():
    """_band_fill on a synthetic hit map: every galactic pixel whose ecliptic |latitude| <= 60 deg hit gives 1;
    removing every other such pixel gives about one half."""
    nside = 16
    npix = hp.nside2npix(nside)
    vec_e = hp.Rotator(coord=["G", "E"])(np.array(hp.pix2vec(nside, np.arange(npix))))
    lat_e = np.degrees(np.arcsin(np.clip(vec_e[2], -1.0, 1.0)))
    band = np.abs(lat_e) <= 60.0
    hits = band.astype(np.int64)
    assert _band_fill(hits) == 1.0
    idx = np.flatnonzero(band)
    hits[idx[::2]] = 0
    assert 0.45 < _band_fill(hits) < 0.55


def test_difference_spectrum_is_the_pseudo_cl_of_the_difference_map(runs):
    """cl_difference: healpy.anafast of the difference map, observed mean removed, divided by the observed
    fraction, to the band limit min(3 nside - 1, lmax) = 47."""
    res = runs[1.3]
    diff = res.maps["difference"]
    seen = observed(diff)
    x = np.where(seen, diff - diff[seen].mean(), 0.0)
    np.testing.assert_array_equal(res.ell, np.arange(48))
    # the same transform of the same map: rounding only
    np.testing.assert_allclose(res.cl_difference, hp.anafast(x, lmax=47, iter=3) / seen.mean(), rtol=1e-10,
                               atol=1e-12 * res.cl_difference.max())
    assert res.rms_difference == pytest.approx(np.sqrt(np.mean((diff[seen] - diff[seen].mean()) ** 2)), rel=1e-12)
