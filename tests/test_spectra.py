"""Angular power spectra of maps: recovery, cut-sky correction, UNSEEN handling, noise spectra, Fig. 9."""
import math

import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.models.instrument import LFI30
from gsc_harmonic.units import JULIAN_YEAR_S
from gsc_harmonic.analysis.spectra import (angular_spectrum, beam_window, combine_maps, delta_t, galactic_cut_mask,
                                  lfi_white_noise_cl, observed, pixel_noise_sigma, white_noise_cl)

NSIDE = 64


def synth_alm(cl, rng):
    """Gaussian a_lm of a given C_ell with our own Generator (healpy.synfast uses the global RNG)."""
    lmax = len(cl) - 1
    ell, m = hp.Alm.getlm(lmax)
    amp = np.sqrt(np.asarray(cl)[ell])
    re = rng.normal(size=ell.size)
    im = rng.normal(size=ell.size)
    alm = np.where(m == 0, amp * re, amp * (re + 1j * im) / math.sqrt(2.0))
    return alm.astype(np.complex128)


def test_recovers_a_known_spectrum_within_cosmic_variance(rng):
    lmax = 2 * NSIDE
    ell = np.arange(lmax + 1)
    cl_in = 1e-10 * (ell + 10.0) ** -2.0
    cl_in[:2] = 0.0
    alm = synth_alm(cl_in, rng)
    m = hp.alm2map(alm, NSIDE, lmax=lmax)
    ell_out, cl = angular_spectrum(m, lmax=lmax, remove_monopole=False)
    np.testing.assert_array_equal(ell_out, ell)
    # the estimator itself: equals the realisation's own spectrum (quadrature at lmax = 2 nside, iter=3)
    cl_real = hp.alm2cl(alm)
    np.testing.assert_allclose(cl[2:], cl_real[2:], rtol=2e-3)
    # against the input: relative cosmic variance sqrt(2 / (2 ell + 1)) per ell, 5 sigma
    sig = np.sqrt(2.0 / (2 * ell[2:] + 1))
    assert np.all(np.abs(cl[2:] / cl_in[2:] - 1) < 5 * sig)
    # pooled over ell = 2..lmax: chi^2-like mean of (ratio-1)/sig must be small
    z = (cl[2:] / cl_in[2:] - 1) / sig
    assert abs(z.mean()) < 5 / math.sqrt(z.size)


def test_cut_sky_correction_of_white_noise(rng):
    sigma = 2e-6
    npix = hp.nside2npix(NSIDE)
    noise = rng.normal(scale=sigma, size=npix)
    c_n = hp.nside2pixarea(NSIDE) * sigma ** 2  # expected flat C_ell
    mask = galactic_cut_mask(NSIDE, 30.0)
    f_sky = mask.mean()
    assert f_sky == pytest.approx(0.5, abs=0.01)
    lo, hi = 10, 2 * NSIDE
    _, full = angular_spectrum(noise)
    _, cut = angular_spectrum(noise, mask=mask)
    ell = np.arange(lo, hi + 1)
    # each C_ell is an average of ~(2l+1) f_sky modes: rel. var 2/((2l+1) f_sky); pooled over ell
    n_modes_full = np.sum(2 * ell + 1)
    tol_full = 5 * math.sqrt(2.0 / n_modes_full)
    tol_cut = 5 * math.sqrt(2.0 / (n_modes_full * f_sky))
    assert np.mean(full[lo:hi + 1]) / c_n == pytest.approx(1.0, abs=tol_full)
    assert np.mean(cut[lo:hi + 1]) / c_n == pytest.approx(1.0, abs=tol_cut)
    # without the f_sky correction the cut spectrum would be low by f_sky
    assert np.mean(cut[lo:hi + 1]) * f_sky / c_n < 0.6


def test_galactic_cut_mask_geometry():
    mask = galactic_cut_mask(16, 30.0)
    theta, _ = hp.pix2ang(16, np.arange(hp.nside2npix(16)))
    b = 90.0 - np.degrees(theta)
    assert np.all(np.abs(b[mask]) >= 30.0 - 1e-9) and np.all(np.abs(b[~mask]) < 30.0)
    assert galactic_cut_mask(16, 0.0).all()
    with pytest.raises(ValueError):
        galactic_cut_mask(16, 95.0)
    with pytest.raises(ValueError):
        galactic_cut_mask(15)


def test_unseen_handling(rng):
    npix = hp.nside2npix(16)
    m = rng.normal(size=npix)
    m[:100] = hp.UNSEEN
    m[200] = np.nan
    assert observed(m).sum() == npix - 101
    with pytest.raises(ValueError, match="101 of 3072 pixels are unobserved"):
        angular_spectrum(m)
    with pytest.raises(ValueError, match="fill must be"):
        angular_spectrum(m, fill="nearest")
    with pytest.raises(ValueError, match="full-sky spectra only"):
        angular_spectrum(m, mask="observed", fill="zero")
    for fill in ("mean", "zero"):
        _, cl = angular_spectrum(m, fill=fill)
        assert np.all(np.isfinite(cl))
    # with a mask, unobserved pixels are dropped: same as an explicit mask of the observed pixels
    _, cl_obs = angular_spectrum(m, mask="observed")
    _, cl_all = angular_spectrum(m, mask=np.ones(npix, dtype=bool))
    _, cl_expl = angular_spectrum(np.where(observed(m), m, 0.0), mask=observed(m))
    np.testing.assert_allclose(cl_obs, cl_expl, rtol=1e-12)
    np.testing.assert_allclose(cl_all, cl_expl, rtol=1e-12)
    with pytest.raises(ValueError, match="binary"):
        angular_spectrum(m, mask=np.full(npix, 0.5))
    with pytest.raises(ValueError, match="pixels"):
        angular_spectrum(m, mask=np.ones(npix - 1, dtype=bool))
    with pytest.raises(ValueError, match="no observed pixel inside"):
        angular_spectrum(m, mask=np.arange(npix) < 100)
    with pytest.raises(ValueError, match="no observed pixel"):
        angular_spectrum(np.full(npix, hp.UNSEEN))
    with pytest.raises(ValueError, match="valid HEALPix"):
        angular_spectrum(np.ones(100))


def test_monopole_and_dipole_removal_on_cut_sky():
    nside = 16
    vx, vy, vz = hp.pix2vec(nside, np.arange(hp.nside2npix(nside)))
    m = 3.0 + 0.5 * vx - 0.2 * vz
    mask = galactic_cut_mask(nside, 20.0)
    _, cl = angular_spectrum(m, mask=mask, remove_dipole=True)
    assert np.max(np.abs(cl)) < 1e-25
    _, cl_mono = angular_spectrum(m, mask=mask)  # dipole left in
    assert cl_mono[1] > 1e-3


def test_delta_t_hand_computed_point():
    # ell = 10, C = 2e-12 K^2: sqrt(10 * 21 * 2e-12 / (4 pi)) = sqrt(3.3423e-11) = 5.7812e-6 K
    assert delta_t(10, 2e-12) == pytest.approx(5.7812e-6, rel=1e-4)
    assert delta_t(np.array([0, 1]), np.array([1.0, 0.0])).tolist() == [0.0, 0.0]
    with pytest.raises(ValueError):
        delta_t(2, -1.0)


def test_white_noise_cl_against_nonuniform_hit_map(rng):
    nside, sigma = 32, 5e-6
    npix = hp.nside2npix(nside)
    _, _, z = hp.pix2vec(nside, np.arange(npix))
    hits = (1 + np.round(30 * np.abs(z) ** 3)).astype(np.int64)  # 1 at the equator, 31 at the poles
    hits[np.abs(z) > 0.97] = 0  # unobserved caps
    sig_p = pixel_noise_sigma(sigma, hits)
    assert np.all(sig_p[hits == 0] == hp.UNSEEN)
    np.testing.assert_allclose(sig_p[hits > 0], sigma / np.sqrt(hits[hits > 0]))
    seen = hits > 0
    omega = hp.nside2pixarea(nside)
    _, c_pred = white_noise_cl(sigma_per_sample=sigma, hits=hits, mask="observed")
    assert c_pred[0] == pytest.approx(omega * np.mean(sigma ** 2 / hits[seen]))
    _, c_pred_map = white_noise_cl(sigma_pixel=sig_p, mask="observed")
    np.testing.assert_allclose(c_pred_map, c_pred)
    cut = galactic_cut_mask(nside, 30.0)
    _, c_pred_cut = white_noise_cl(sigma_per_sample=sigma, hits=hits, mask=cut)
    n_real, lo, hi = 8, 2, 2 * nside
    emp, emp_cut = [], []
    for _ in range(n_real):
        noise = np.where(seen, rng.normal(size=npix) * np.where(seen, sig_p, 0.0), hp.UNSEEN)
        emp.append(angular_spectrum(noise, mask="observed")[1][lo:hi + 1])
        emp_cut.append(angular_spectrum(noise, mask=cut)[1][lo:hi + 1])
    ell = np.arange(lo, hi + 1)
    f_sky = seen.mean()
    # non-uniform variance adds scatter: effective modes reduced by <s^2>^2/<s^4>
    s2 = sig_p[seen] ** 2
    eff = np.mean(s2) ** 2 / np.mean(s2 ** 2)
    tol = 5 * math.sqrt(2.0 / (n_real * np.sum(2 * ell + 1) * f_sky * eff))
    assert np.mean(emp) / c_pred[0] == pytest.approx(1.0, abs=tol)
    assert np.mean(emp_cut) / c_pred_cut[0] == pytest.approx(1.0, abs=tol * math.sqrt(2))
    # hits differ between the cut and the full sky, so the two predictions differ
    assert c_pred_cut[0] / c_pred[0] < 0.9
    with pytest.raises(ValueError, match="unobserved"):
        white_noise_cl(sigma_per_sample=sigma, hits=hits)
    with pytest.raises(ValueError, match="either"):
        white_noise_cl(sigma_per_sample=sigma, sigma_pixel=sig_p)
    with pytest.raises(ValueError, match="needs hits"):
        white_noise_cl(sigma_per_sample=sigma)


def test_lfi_white_noise_cl_one_and_four_receivers():
    _, c1 = lfi_white_noise_cl(1, lmax=50)
    _, c4 = lfi_white_noise_cl(4, lmax=50)
    assert c1[0] == pytest.approx(4 * math.pi * (232e-6) ** 2 / JULIAN_YEAR_S, rel=1e-12)
    assert c4[0] == pytest.approx(c1[0] / 4, rel=1e-12)
    # uniform hits from an n_s x n_p run reproduce the uniform-coverage formula
    nside = 8
    npix = hp.nside2npix(nside)
    n_s, n_p = 96, 128  # 12288 samples = 16 per pixel
    hits = np.full(npix, n_s * n_p // npix)
    _, c_hits = lfi_white_noise_cl(1, lmax=20, hits=hits, n_s=n_s, n_p=n_p)
    assert c_hits[0] == pytest.approx(c1[0], rel=1e-12)
    assert delta_t(50, c1[50]) == pytest.approx(math.sqrt(50 * 101 * c1[0] / (4 * math.pi)))


def test_beam_window_and_combine_maps():
    bl2 = beam_window(200)
    np.testing.assert_allclose(bl2, hp.gauss_beam(LFI30.fwhm_rad, lmax=200) ** 2)
    assert bl2[0] == pytest.approx(1.0)
    a = np.array([1.0, hp.UNSEEN, 3.0])
    b = np.array([0.5, 2.0, np.nan])
    out = combine_maps({"intermediate": a, "far": b})
    assert out[0] == 1.5 and out[1] == hp.UNSEEN and out[2] == hp.UNSEEN
    with pytest.raises(KeyError):
        combine_maps({"far": b})


def test_plot_gsc_spectra_smoke(rng):
    from matplotlib.figure import Figure

    from gsc_harmonic.plots.spectra import plot_gsc_spectra

    lmax = 2 * NSIDE
    ell = np.arange(lmax + 1)
    cl_in = np.where(ell >= 2, 1e-12 * (ell + 1.0) ** -2.5, 0.0)
    gsc = hp.alm2map(synth_alm(cl_in, rng), NSIDE, lmax=lmax)
    gsc[galactic_cut_mask(NSIDE, 85.0)] = hp.UNSEEN  # unobserved polar caps
    cut = galactic_cut_mask(NSIDE, 30.0)
    spectra = {}
    for label, mask in (("intermediate, full sky", "observed"), (r"intermediate, $|b|\geq30^\circ$", cut)):
        e, cl = angular_spectrum(gsc, mask=mask, lmax=lmax)
        spectra[label] = (e, delta_t(e, np.clip(cl, 0, None)))
    refs = {}
    for n in (1, 4):
        e, c = lfi_white_noise_cl(n, lmax=lmax)
        refs[f"white noise, {n} receiver{'s' if n > 1 else ''}"] = (e, delta_t(e, c))
    cmb_cl = np.where(ell >= 2, 6e-10 * 2 * np.pi / (ell * (ell + 1.0) + 1e-30), 0.0) * beam_window(lmax)
    fig = plot_gsc_spectra(spectra, refs, cmb=(ell, delta_t(ell, cmb_cl)))
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert ax.get_xlabel() and ax.get_ylabel()
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    assert len(ax.get_lines()) == 5
    import matplotlib.pyplot as plt
    plt.close(fig)
    with pytest.raises(ValueError):
        plot_gsc_spectra({}, {})


def test_fill_mean_and_zero_are_what_they_say():
    """A constant map c with holes: fill="mean" gives the constant back, so after the monopole removal every C_l
    vanishes; fill="zero" without monopole removal is healpy's C_l of the map with 0 in the holes."""
    nside, c = 8, 3.0
    m = np.full(hp.nside2npix(nside), c)
    m[[5, 100, 400, 700]] = hp.UNSEEN
    ell, cl = angular_spectrum(m, fill="mean")
    np.testing.assert_array_equal(ell, np.arange(3 * nside))          # default lmax = 3 nside - 1
    # a constant removed by least squares: rounding of c^2 4 pi only
    assert np.max(np.abs(cl)) < 1e-24 * 4 * np.pi * c ** 2
    _, cl0 = angular_spectrum(m, fill="zero", remove_monopole=False)
    z = np.where(m == hp.UNSEEN, 0.0, m)
    # the same healpy transform of the same map: rounding only
    np.testing.assert_allclose(cl0, hp.anafast(z, lmax=3 * nside - 1, iter=3), rtol=1e-12, atol=1e-20)


def test_dipole_only_removal_keeps_the_monopole():
    """remove_monopole=False, remove_dipole=True on c + d.n: the monopole stays, C_0 = 4 pi c^2 (healpy's
    a_00 = sqrt(4 pi) c), and the dipole goes, C_1 = 0; with both removed C_0 = 0 too."""
    nside, c = 16, 2.0
    x, y, z = hp.pix2vec(nside, np.arange(hp.nside2npix(nside)))
    m = c + 0.7 * x - 0.4 * y + 1.1 * z
    _, cl = angular_spectrum(m, remove_monopole=False, remove_dipole=True)
    # what is left is the constant: healpy's own C_0 of it to rounding, and 4 pi c^2 to healpy's quadrature
    # error at nside 16 (2e-5 measured)
    assert cl[0] == pytest.approx(hp.anafast(np.full(m.size, c), lmax=3 * nside - 1, iter=3)[0], rel=1e-10)
    assert cl[0] == pytest.approx(4 * np.pi * c ** 2, rel=1e-4)
    assert cl[1] < 1e-12 * cl[0]
    _, both = angular_spectrum(m, remove_monopole=True, remove_dipole=True)
    assert both[0] < 1e-12 * cl[0] and both[1] < 1e-12 * cl[0]


def test_lfi_white_noise_cl_with_hits_averages_over_the_given_mask():
    """With hits and a mask, C_N = Omega_pix sigma^2 <1/hits> over the kept pixels (sigma: one simulated sample's
    equivalent rms); the mask given is the one used (not every observed pixel)."""
    nside, n_s, n_p = 16, 90, 120
    npix = hp.nside2npix(nside)
    hits = 1 + np.arange(npix) % 7
    _, _, z = hp.pix2vec(nside, np.arange(npix))
    hits[z > 0] *= 10                                  # north less noisy: a northern mask lowers the mean
    keep = z > 0.3
    sigma = LFI30.equivalent_sample_sigma(n_s, n_p, 1)
    _, cl = lfi_white_noise_cl(1, lmax=10, hits=hits, n_s=n_s, n_p=n_p, mask=keep)
    # closed form in double precision: rounding only
    np.testing.assert_allclose(cl, hp.nside2pixarea(nside) * sigma ** 2 * np.mean(1.0 / hits[keep]), rtol=1e-12)
    _, cl_all = lfi_white_noise_cl(1, lmax=10, hits=hits, n_s=n_s, n_p=n_p)
    np.testing.assert_allclose(cl_all, hp.nside2pixarea(nside) * sigma ** 2 * np.mean(1.0 / hits), rtol=1e-12)
