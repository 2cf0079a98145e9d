"""Polarized straylight analysis and figures: EE/BB pseudo-spectra, references, white noise, leakage.

The checks of ``gsc_harmonic.analysis.pol_spectra`` on synthetic maps whose
answer is known (a pure-E field, white noise binned by the package's own I, Q, U
map-maker, maps with Q = U = 0), and of ``gsc_harmonic.plots.pol_maps`` /
``plots.pol_spectra`` (the figures' panels and curves).
"""
import math

import healpy as hp
import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from gsc_harmonic.analysis.pol_spectra import (POL_NOISE_FACTOR, POL_SPECTRA,  # noqa: E402
                                               bin_spectrum, cmb_pol_references, d_ell, leakage_summary,
                                               observed_iqu, pol_angular_spectra, pol_map_spectra,
                                               pol_white_noise_cl, polarized_intensity, tensor_label)
from gsc_harmonic.analysis.spectra import beam_window, galactic_cut_mask, lfi_white_noise_cl  # noqa: E402
from gsc_harmonic.maps.pol_binning import coadd_iqu  # noqa: E402
from gsc_harmonic.models.cmb import cmb_spectra, load_pol_table  # noqa: E402
from gsc_harmonic.models.instrument import LFI30  # noqa: E402
from gsc_harmonic.plots import plot_pol_maps, plot_pol_spectra  # noqa: E402
from gsc_harmonic.plots.pol_maps import pol_components  # noqa: E402
from gsc_harmonic.sky.random import gaussian_teb_alm  # noqa: E402
from gsc_harmonic.units import rj_over_cmb  # noqa: E402

NSIDE = 64
LMAX = 2 * NSIDE


def pure_e_maps(rng, nside=NSIDE, lmax=LMAX, amp=1e-12):
    """(3, npix) T = 0, Q, U of a Gaussian pure-E field, its a_lm and the input C_EE (K^2)."""
    ell = np.arange(lmax + 1)
    cls = np.zeros((4, lmax + 1))
    cls[1, 2:] = amp * (ell[2:] + 10.0) ** -2.0
    alm = gaussian_teb_alm(cls, rng)
    return hp.alm2map(alm, nside, lmax=lmax, pol=True), alm, cls[1]


def test_pure_e_gives_bb_zero_and_ee_of_the_input(rng):
    m, alm, cl_ee = pure_e_maps(rng)
    ell, cls = pol_angular_spectra(m, lmax=LMAX, mask=None, remove_monopole=False)
    assert cls.shape == (6, LMAX + 1) and POL_SPECTRA[1:3] == ("EE", "BB")
    # the estimator: the realisation's own EE; no B (E and B swapped would fail both)
    real = hp.alm2cl(alm)
    np.testing.assert_allclose(cls[1, 2:], real[1, 2:], rtol=2e-3)
    assert np.max(cls[2, 2:] / cls[1, 2:]) < 1e-8
    # against the input: cosmic variance sqrt(2 / (2 ell + 1)) per ell, 5 sigma, and the mean
    sig = np.sqrt(2.0 / (2 * ell[2:] + 1))
    assert np.max(np.abs(cls[1, 2:] / cl_ee[2:] - 1.0) / sig) < 5.0
    assert abs(np.mean(cls[1, 2:] / cl_ee[2:]) - 1.0) < 5.0 * np.sqrt(np.mean(sig ** 2) / sig.size)
    # T = 0: TT, TE, TB vanish
    assert np.max(np.abs(cls[[0, 3, 5], 2:])) < 1e-8 * np.max(cls[1])


def test_cut_sky_is_divided_by_the_kept_fraction_and_mixes_e_into_b(rng):
    """|b| >= 30 deg (f_sky = 1/2): EE / f_sky within a cosmic-variance tolerance, BB the cut's E->B share."""
    m, _, cl_ee = pure_e_maps(rng)
    cut = galactic_cut_mask(NSIDE, 30.0)
    ell, cls = pol_angular_spectra(m, lmax=LMAX, mask=cut, remove_monopole=False)
    sel = ell >= 10
    ratio = np.mean(cls[1, sel] / cl_ee[sel])
    # ~119 multipoles on half the sky: the mean ratio's cosmic variance ~ sqrt(2 / (f_sky sum(2l+1))) ~ 1 %;
    # the cut moves a few per cent of EE into BB, so the ratio sits a little below 1 (without /f_sky: 0.47)
    assert 0.85 < ratio < 1.05
    # E -> B through the sharp cut: a few per cent at ell >= 10, more on large scales (docstring figures)
    frac = [np.mean(cls[2, lo:hi + 1]) / np.mean(cls[1, lo:hi + 1]) for lo, hi in ((2, 9), (10, 29), (60, 128))]
    assert 0.05 < frac[0] < 0.35 and 0.02 < frac[1] < 0.15 and frac[2] < 0.04
    # an "observed" mask equals passing the kept pixels explicitly
    masked = m.copy()
    masked[:, ~cut] = hp.UNSEEN
    _, again = pol_angular_spectra(masked, lmax=LMAX, mask="observed", remove_monopole=False)
    np.testing.assert_allclose(again, cls, rtol=1e-12, atol=1e-30)


def test_unobserved_pixels_and_bad_inputs(rng):
    m, _, _ = pure_e_maps(rng, nside=16, lmax=32)
    m[2, 5] = hp.UNSEEN
    assert not observed_iqu(m)[5] and observed_iqu(m).sum() == m.shape[1] - 1
    p = polarized_intensity(m)
    assert p[5] == hp.UNSEEN
    # P = sqrt(Q^2 + U^2) where observed: numpy's hypot to its rounding (np.allclose's default atol of 1e-8
    # would not see a wrong P on maps this small)
    np.testing.assert_allclose(p[:5], np.hypot(m[1, :5], m[2, :5]), rtol=1e-15, atol=0)
    with pytest.raises(ValueError, match="unobserved"):
        pol_angular_spectra(m, mask=None)
    with pytest.raises(ValueError, match=r"\(3, npix\)"):
        pol_angular_spectra(m[:2])
    with pytest.raises(ValueError, match="no observed pixel"):
        pol_angular_spectra(m, mask=np.zeros(m.shape[1], dtype=bool))


def test_white_noise_factor_two_from_the_map_maker(rng):
    """Q, U of single-polarization detectors at uniform angles: variance 2 sigma^2 / N, so C_N^EE = C_N^BB = 2 C_N^TT."""
    ell, cl_t = lfi_white_noise_cl(4, lmax=50)
    ell_p, cl_p = pol_white_noise_cl(4, lmax=50)
    np.testing.assert_array_equal(ell_p, ell)
    np.testing.assert_allclose(cl_p, 2.0 * cl_t, rtol=0, atol=0)
    assert POL_NOISE_FACTOR == 2.0
    # with hits, the same factor over the run's coverage
    hits = np.full(hp.nside2npix(8), 10)
    np.testing.assert_allclose(pol_white_noise_cl(1, lmax=20, hits=hits, n_s=90, n_p=90)[1],
                               2.0 * lfi_white_noise_cl(1, lmax=20, hits=hits, n_s=90, n_p=90)[1], rtol=1e-15)
    # Monte Carlo: 4 detectors (psi = 0, 45, 90, 135 deg plus a random common angle), N passes per pixel
    nside, n_pass, sigma = 16, 8, 1e-4
    npix = hp.nside2npix(nside)
    pix = np.tile(np.arange(npix), 4 * n_pass)
    common = np.repeat(rng.uniform(0, np.pi, n_pass), 4 * npix)
    psi = common + np.tile(np.repeat(np.radians([0.0, 45.0, 90.0, 135.0]), npix), n_pass)
    iqu, hits, _ = coadd_iqu(pix, psi, rng.normal(0.0, sigma, pix.size), nside)
    _, cls = pol_angular_spectra(iqu, mask=None, remove_monopole=False)
    c_t = hp.nside2pixarea(nside) * sigma ** 2 / (4 * n_pass)  # Omega_pix sigma^2 / N
    tt, ee, bb = (np.mean(cls[k, 2:]) for k in (0, 1, 2))
    # the mean over ~45 multipoles of ~2000 modes: ~3 % scatter
    assert tt == pytest.approx(c_t, rel=0.1)
    assert ee == pytest.approx(POL_NOISE_FACTOR * c_t, rel=0.1) and bb == pytest.approx(POL_NOISE_FACTOR * c_t, rel=0.1)


def test_reference_spectra_are_the_cmb_tables_times_the_beam_window():
    lmax = 300
    refs = cmb_pol_references(lmax)
    win = beam_window(lmax, LFI30.fwhm_rad)
    np.testing.assert_allclose(win, hp.gauss_beam(math.radians(33.0 / 60.0), lmax=lmax) ** 2, rtol=1e-3)
    _, base = cmb_spectra(lmax)
    np.testing.assert_allclose(refs["CMB EE"], base[1] * win, rtol=1e-15)
    np.testing.assert_allclose(refs["CMB BB lensing"], base[2] * win, rtol=1e-15)
    # the tensor curves are r times the r = 1 table alone (D_ell muK^2 thermodynamic -> C_ell K_RJ^2)
    _, dl_t, _ = load_pol_table("tensor_r1")
    ell = np.arange(lmax + 1)
    cl_r1 = np.zeros(lmax + 1)
    cl_r1[2:] = dl_t[2, : lmax - 1] * 1e-12 * 2 * np.pi / (ell[2:] * (ell[2:] + 1.0)) * rj_over_cmb(30.0) ** 2
    for r in (0.01, 0.001):
        np.testing.assert_allclose(refs[tensor_label(r)][2:], r * cl_r1[2:] * win[2:], rtol=1e-9)
    assert set(refs) == {"CMB EE", "CMB BB lensing", tensor_label(0.01), tensor_label(0.001)}
    # r = 0.01 is D_80 ~ 6.5e-4 muK^2 before the beam (docstring of models.cmb)
    assert 1e12 * d_ell(80, refs[tensor_label(0.01)][80] / win[80]) == pytest.approx(6.47e-4 * rj_over_cmb(30) ** 2,
                                                                                     rel=0.01)


def test_leakage_summary_of_unpolarized_maps_is_zero_and_scales_with_q(rng):
    npix = hp.nside2npix(16)
    i_map = 1e-6 * (1.0 + rng.random(npix))
    iqu = np.stack([i_map, np.zeros(npix), np.zeros(npix)])
    iqu[:, :10] = hp.UNSEEN
    s = leakage_summary({"main": iqu, "intermediate": iqu, "far": iqu})
    assert set(s["regions"]) == {"main", "intermediate", "far", "GSC"}
    for reg in s["regions"].values():
        for e in reg.values():
            assert e["p_rms_K"] == 0.0 and e["q_rms_K"] == 0.0 and e["p_over_i_rms"] == 0.0
            n_bins = len(s["bins"])  # nside 16: lmax 47, the bins up to 30-47
            assert n_bins == 4 and e["ee_dl_K2"] == [0.0] * n_bins and e["bb_dl_K2"] == [0.0] * n_bins
            assert e["i_rms_K"] > 0
    # Q = 0.1 I, U = 0: P / I = 0.1 exactly, EE + BB > 0
    pol = iqu.copy()
    pol[1, 10:] = 0.1 * i_map[10:]
    e = leakage_summary({"main": pol}, gsc=False)["regions"]["main"]["observed"]
    assert e["p_over_i_rms"] == pytest.approx(0.1, rel=1e-12)
    assert e["f_sky"] == pytest.approx(1 - 10 / npix)
    assert min(e["ee_dl_K2"][0], e["bb_dl_K2"][0]) > 0


def test_bin_spectrum():
    ell = np.arange(10)
    np.testing.assert_allclose(bin_spectrum(ell, ell.astype(float), [(2, 4), (5, 9), (8, 20)]), [3.0, 7.0, 8.5])
    assert np.isnan(bin_spectrum(ell, ell, [(12, 14)])[0])
    with pytest.raises(ValueError, match="empty"):
        bin_spectrum(ell, ell, [(5, 4)])


def synthetic_run(rng, nside=16):
    """Region -> I, Q, U (main bright, intermediate/far faint), a few unobserved pixels."""
    npix = hp.nside2npix(nside)
    maps = {}
    for name, amp in (("main", 1e-4), ("intermediate", 1e-6), ("far", 1e-6)):
        m = amp * rng.normal(size=(3, npix))
        m[:, :20] = hp.UNSEEN
        maps[name] = m
    return maps


def test_pol_map_spectra_labels_and_gsc_sum(rng):
    maps = synthetic_run(rng)
    ps = pol_map_spectra(maps)
    assert list(ps.spectra) == ["intermediate", "intermediate, |b| >= 30 deg", "far", "far, |b| >= 30 deg", "GSC",
                                "GSC, |b| >= 30 deg"]
    assert list(ps.references) == ["main pattern", "main pattern, |b| >= 30 deg"]
    assert list(ps.noise) == ["white noise, 4 receivers"]
    gsc = maps["intermediate"] + maps["far"]
    gsc[:, :20] = hp.UNSEEN
    np.testing.assert_allclose(ps.spectra["GSC"], pol_angular_spectra(gsc, mask="observed")[1], rtol=1e-12)
    assert ps.f_sky["GSC"] == pytest.approx(1 - 20 / maps["far"].shape[1])
    spec, refs, noise = ps.pairs("d_ell")
    assert list(noise) == list(ps.noise)
    assert set(spec) == {"EE", "BB"} and "CMB EE" in refs["EE"] and "CMB BB lensing" in refs["BB"]
    assert tensor_label(0.001) in refs["BB"] and "CMB EE" not in refs["BB"]
    np.testing.assert_allclose(spec["BB"]["far"][1], d_ell(ps.ell, ps.spectra["far"][2]))
    b = ps.binned()
    assert b["bins"] == [[2, 5], [6, 11], [12, 29], [30, 47]]  # nside 16: cut to lmax 47
    assert len(b["spectra"]["far"]["EE"]) == 4 and len(b["cmb"]["CMB EE"]) == 4


# ---------------------------------------------------------------- figures

def _save(fig, path):
    fig.savefig(path, dpi=60)
    plt.close(fig)
    assert path.exists() and path.stat().st_size > 10_000


def test_pol_maps_figure(rng, tmp_path):
    maps = synthetic_run(rng)
    before = {k: v.copy() for k, v in maps.items()}
    fig = plot_pol_maps(maps, xsize=200)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == [f"{r}: {c}" for r in maps for c in ("Q", "U", "P")]
    _save(fig, tmp_path / "pol_maps.png")
    for k in maps:
        np.testing.assert_array_equal(maps[k], before[k])
    parts = pol_components(maps["far"])
    assert np.all(parts["P"][:20] == hp.UNSEEN) and np.all(parts["Q"][:20] == hp.UNSEEN)
    np.testing.assert_allclose(parts["P"][20:], np.hypot(maps["far"][1, 20:], maps["far"][2, 20:]))
    with pytest.raises(ValueError, match="components"):
        plot_pol_maps(maps, components=("E",))


def test_pol_spectra_figure(rng, tmp_path):
    ps = pol_map_spectra(synthetic_run(rng))
    fig = plot_pol_spectra(*ps.pairs("d_ell"))
    axes = fig.axes
    assert [ax.get_title() for ax in axes] == ["EE", "BB"]
    ee = [ln.get_label() for ln in axes[0].get_lines()]
    bb = [ln.get_label() for ln in axes[1].get_lines()]
    assert ee == list(ps.spectra) + list(ps.references) + ["CMB EE", "white noise, 4 receivers"]
    assert bb == list(ps.spectra) + list(ps.references) + ["CMB BB lensing", tensor_label(0.01), tensor_label(0.001),
                                                           "white noise, 4 receivers"]
    assert "D_\\ell" in axes[0].get_ylabel()
    # the CMB curves are black, the noise dotted; the drawn values are the inputs in muK^2
    line = {ln.get_label(): ln for ln in axes[1].get_lines()}
    assert line["CMB BB lensing"].get_color() == "k" and line["white noise, 4 receivers"].get_linestyle() == ":"
    x, y = line["CMB BB lensing"].get_data()
    np.testing.assert_allclose(y, 1e12 * d_ell(x, ps.cmb["CMB BB lensing"][x.astype(int)]))
    _save(fig, tmp_path / "pol_spectra.png")
    fig = plot_pol_spectra(*ps.pairs("delta_t"), quantity="delta_t", kinds=["BB"])
    assert len(fig.axes) == 1 and "delta T" in fig.axes[0].get_ylabel()
    plt.close(fig)
    with pytest.raises(ValueError, match="quantity"):
        plot_pol_spectra({}, {}, quantity="dl")


def _anafast_cut(iqu, keep, lmax):
    """healpy.anafast(pol=True) of I (kept mean removed), Q, U with the other pixels 0, over the kept fraction."""
    x = np.where(keep, iqu, 0.0)
    x[0, keep] -= x[0, keep].mean()
    return np.asarray(hp.anafast(x, lmax=lmax, iter=3, pol=True)) / keep.mean()


def test_leakage_summary_numbers_by_hand():
    """Rms of I, Q, U, P = sqrt(<Q^2 + U^2>) and P/I over the observed pixels; binned D_l of EE, BB, TE from
    healpy's anafast in the order TT, EE, BB, TE; a bin starting at lmax is kept as (lmax, lmax); GSC is the
    sum of every region but the first, and only with at least two of them."""
    rng = np.random.default_rng(12)
    nside, lmax = 8, 6
    npix = hp.nside2npix(nside)
    base = np.stack([1e-5 * (2.0 + rng.random(npix)), 1e-6 * rng.normal(size=npix), 2e-6 * rng.normal(size=npix)])
    base[:, :7] = hp.UNSEEN
    other = base.copy()
    other[:, 7:] *= 0.5
    s = leakage_summary({"main": 3 * base, "a": base, "b": other}, bins=((2, 5), (6, 11), (12, 20)), lmax=lmax)
    assert s["bins"] == [[2, 5], [6, 6]]
    seen = np.arange(npix) >= 7
    for name, m in (("a", base), ("GSC", base + other)):
        e = s["regions"][name]["observed"]
        i, q, u = (m[k, seen] for k in range(3))
        # sums of a few hundred doubles: rounding 1e-12
        assert e["q_rms_K"] == pytest.approx(np.sqrt(np.mean(q ** 2)), rel=1e-12)
        assert e["u_rms_K"] == pytest.approx(np.sqrt(np.mean(u ** 2)), rel=1e-12)
        assert e["p_rms_K"] == pytest.approx(np.sqrt(np.mean(q ** 2 + u ** 2)), rel=1e-12)
        assert e["p_over_i_rms"] == pytest.approx(np.sqrt(np.mean(q ** 2 + u ** 2) / np.mean(i ** 2)), rel=1e-12)
        cls = _anafast_cut(np.where(seen, m, 0.0), seen, lmax)
        ell = np.arange(lmax + 1)
        dl = ell * (ell + 1) * cls / (2 * np.pi)
        for key, k in (("ee_dl_K2", 1), ("bb_dl_K2", 2), ("te_dl_K2", 3)):
            # the same healpy transform: rounding only
            np.testing.assert_allclose(e[key], [dl[k, 2:6].mean(), dl[k, 6]], rtol=1e-9)
    two = leakage_summary({"main": base, "a": base}, lmax=lmax)
    assert set(two["regions"]) == {"main", "a"}


def test_gsc_is_unseen_wherever_any_region_lacks_any_of_i_q_u():
    """A pixel counts as observed only where I, Q and U all are (module docstring): a region with only its U
    unobserved at a pixel removes that pixel from its spectra and from the GSC sum, in all three maps."""
    rng = np.random.default_rng(5)
    npix = hp.nside2npix(8)
    maps = {n: 1e-6 * rng.normal(size=(3, npix)) for n in ("main", "intermediate", "far")}
    maps["far"][2, [3, 40, 99]] = hp.UNSEEN                 # U only
    assert np.array_equal(np.flatnonzero(~observed_iqu(maps["far"])), [3, 40, 99])
    ps = pol_map_spectra(maps, lmax=10)
    assert ps.f_sky["far"] == pytest.approx(1 - 3 / npix, rel=1e-12)
    assert ps.f_sky["GSC"] == pytest.approx(1 - 3 / npix, rel=1e-12)
    gsc = maps["intermediate"] + maps["far"]
    keep = observed_iqu(maps["far"])
    # the same healpy transform of the same maps: rounding only
    np.testing.assert_allclose(ps.spectra["GSC"], _anafast_cut(gsc, keep, 10), rtol=1e-9, atol=1e-30)


def test_pol_map_spectra_noise_and_cmb_references_follow_their_arguments():
    """noise_receivers n: C_N^EE = 2 x 4 pi NET^2 / (n mission) (uniform coverage); fwhm_rad: the CMB references
    are the tables times that beam's b_l^2; delta T of a negative C_l is shown as 0, not sqrt(|C_l|); the cut set
    is the |b| >= 30 deg part."""
    rng = np.random.default_rng(1)
    maps = {n: 1e-6 * rng.normal(size=(3, hp.nside2npix(8))) for n in ("main", "far")}
    fwhm = np.radians(2.0)
    ps = pol_map_spectra(maps, lmax=20, noise_receivers=(1, 4), fwhm_rad=fwhm)
    for n, lab in ((1, "white noise, 1 receiver"), (4, "white noise, 4 receivers")):
        # closed form: rounding only
        np.testing.assert_allclose(ps.noise[lab], 2.0 * LFI30.white_noise_cl_uniform(n), rtol=1e-12)
    _, cl = cmb_spectra(20, units="K_RJ", frequency_ghz=30.0)
    np.testing.assert_allclose(ps.cmb["CMB EE"], cl[1] * hp.gauss_beam(fwhm, lmax=20) ** 2, rtol=1e-12)
    assert list(ps.references) == ["main pattern", "main pattern, |b| >= 30 deg"]
    dt = ps.curve(np.array([0.0, -4.0, 4.0] + [0.0] * 18), "delta_t")
    assert dt[1] == 0.0 and dt[2] == pytest.approx(np.sqrt(2 * 5 * 4.0 / (4 * np.pi)), rel=1e-12)
    # the cut set keeps |b| >= 30 deg of the observed pixels (all here)
    cut = galactic_cut_mask(8, 30.0)
    assert ps.f_sky["far, |b| >= 30 deg"] == pytest.approx(cut.mean(), rel=1e-12)
    np.testing.assert_allclose(ps.spectra["far, |b| >= 30 deg"], _anafast_cut(maps["far"], cut, 20), rtol=1e-9,
                               atol=1e-30)
