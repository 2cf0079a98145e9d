"""Reference spectra: shipped CMB tables, unit conversion, foreground formulas, beams."""
from __future__ import annotations

import healpy as hp
import numpy as np
import pytest

from gsc_harmonic import units
from gsc_harmonic.analysis.spectra import delta_t
from gsc_harmonic.models import cmb
from gsc_harmonic.models import foregrounds as fg
from gsc_harmonic.sky.random import gaussian_alm, gaussian_teb_alm

H, KB, C = 6.62607015e-34, 1.380649e-23, 299792458.0


# ---------------------------------------------------------------- CMB tables

@pytest.mark.parametrize("model", sorted(cmb.MODELS))
def test_tables_load_with_provenance(model):
    ell, dl, header = cmb.load_table(model)
    assert ell[0] == 2 and ell[-1] == 2000 and ell.size == 1999
    assert np.all(np.isfinite(dl)) and np.all(dl > 0)
    text = "\n".join(header)
    for word in ("CAMB", "generated:", "n_s", "T_CMB", "normalisation", "muK^2"):
        assert word in text, f"{model} header lacks {word!r}"


def test_lcdm_first_peak():
    ell, dl, _ = cmb.load_table("lcdm")
    sel = (ell > 100) & (ell < 400)
    i = np.argmax(dl[sel])
    # Planck 2018 best fit: first peak ~5730 muK^2 at l ~ 220
    assert 215 <= ell[sel][i] <= 225
    assert 5700.0 < dl[sel][i] < 5800.0


def test_scdm_is_bunn_white_cobe_normalised():
    ell, dl, header = cmb.load_table("scdm_n0.9")
    c10, d1, d2 = cmb.bunn_white_c10(ell, dl)
    t0_uk = 2.726e6  # the table's T0 (header)
    assert "T_CMB = 2.726 K" in "\n".join(header)
    d10_expected = 110.0 * c10 / (2.0 * np.pi) * t0_uk**2
    # table written with 8 significant digits
    assert dl[ell == 10][0] == pytest.approx(d10_expected, rel=1e-6)
    # implied quadrupole normalisation of a red-tilted (n = 0.9) model: near COBE's 18-20 muK
    c2_uk2 = dl[0] * 2.0 * np.pi / 6.0
    q = cmb.qrms_ps_from_c2(c2_uk2)
    assert 18.0 < q < 20.5
    # plateau: D_l within 30 % of D_10 over 3 <= l <= 20 (Sachs-Wolfe + early rise)
    low = dl[(ell >= 3) & (ell <= 20)]
    assert np.all(np.abs(low / dl[ell == 10][0] - 1) < 0.3)


def test_bunn_white_flat_spectrum_matches_cobe_n1_qrms():
    # A flat D_l (n = 1 Sachs-Wolfe) has D' = D'' = 0: 1e11 C_10 = 0.64575, and its
    # Q_rms-PS = sqrt(5 C_2 / 4 pi) T0 must match the 4-yr DMR n = 1 value 18 +- 1.6 muK.
    ell = np.arange(2, 31)
    c10, d1, d2 = cmb.bunn_white_c10(ell, np.full(ell.size, 7.0))
    assert (d1, d2) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert c10 == pytest.approx(0.64575e-11, rel=1e-12)
    c2 = c10 * 110.0 / 6.0  # flat l(l+1)C_l
    q = cmb.qrms_ps_from_c2(c2) * 2.726e6
    assert abs(q - 18.0) < 1.6


def test_bunn_white_recovers_fitted_shape():
    # D_l/D_10 = 1 + a x + b x^2 / 2 exactly, x = log10 l - 1: the fit returns (a, b)
    ell = np.arange(2, 31)
    x = np.log10(ell) - 1.0
    _, d1, d2 = cmb.bunn_white_c10(ell, 3.0 * (1 + 0.2 * x + 0.5 * 0.7 * x**2))
    assert (d1, d2) == pytest.approx((0.2, 0.7), abs=1e-12)


# ------------------------------------------------------ polarization tables

@pytest.mark.parametrize("name", sorted(cmb.POL_TABLES))
def test_pol_tables_load_with_provenance(name):
    ell, dl, header = cmb.load_pol_table(name)
    assert dl.shape == (4, 1999) and ell[0] == 2 and ell[-1] == 2000
    assert np.all(np.isfinite(dl)) and np.all(dl[:3] > 0)  # TT, EE, BB > 0 (TE changes sign)
    assert np.all(dl[3] ** 2 <= dl[0] * dl[1] * (1 + 1e-6))  # a valid covariance at every l
    text = "\n".join(header)
    for word in ("CAMB 2.0.5", "generated:", "T_CMB", "normalisation", "muK^2", "D_TT  D_EE  D_BB  D_TE"):
        assert word in text, f"{name} header lacks {word!r}"


def test_lcdm_pol_table_is_the_lcdm_model():
    _, dl, header = cmb.load_pol_table("lcdm_pol")
    _, tt, _ = cmb.load_table("lcdm")
    np.testing.assert_array_equal(dl[0], tt)  # the same CAMB run settings: TT digit for digit
    assert "r = 0" in "\n".join(header)


def test_lensing_and_tensor_bb_orders_of_magnitude():
    ell, dl, _ = cmb.load_pol_table("lcdm_pol")
    _, dt, header = cmb.load_pol_table("tensor_r1")
    assert "n_t = 0.0" in "\n".join(header)
    i80 = int(np.nonzero(ell == 80)[0][0])
    # lensing B on large scales is close to white noise of ~5 muK-arcmin: D_80 = 2.2e-3 muK^2 (table: 2.05e-3)
    white = 80 * 81 / (2 * np.pi) * (5.0 * np.pi / 180 / 60) ** 2
    assert 0.7 * white < dl[2, i80] < 1.3 * white
    # the lensing-BB peak, ~0.1 muK^2 near l ~ 1000
    j = int(np.argmax(dl[2]))
    assert 700 < ell[j] < 1200 and 0.07 < dl[2, j] < 0.13
    # tensors: the recombination bump near l ~ 80-90; for r = 0.01, D_80^BB of order 1e-3 muK^2
    # (table: 6.47e-4; the window is a factor 2 either way)
    k = 20 + int(np.argmax(dt[2, 18:200]))
    assert 70 <= ell[k] <= 110
    assert 3.0e-4 < 0.01 * dt[2, i80] < 1.3e-3
    # the EE reionisation bump (tau = 0.054) at l < 10 and the first EE peak at l ~ 1000 (D_EE ~ 40 muK^2)
    assert dl[1, 0] > dl[1, 20 - 2]
    assert 900 < ell[np.argmax(dl[1])] < 1100 and 30 < dl[1].max() < 55


def test_cmb_spectra_units_order_and_r_scaling():
    ell, cls = cmb.cmb_spectra(1500)
    assert cls.shape == (4, 1501) and ell.size == 1501 and np.all(cls[:, :2] == 0.0)
    g2 = units.rj_over_cmb(30.0) ** 2
    _, cls_cmb = cmb.cmb_spectra(1500, units="K_CMB")
    np.testing.assert_allclose(cls, cls_cmb * g2, rtol=1e-15)  # every spectrum, TE included, times g^2
    _, tt = cmb.cmb_cl("lcdm", 1500)
    np.testing.assert_allclose(cls[0], tt, rtol=1e-15)
    ell_t, dl, _ = cmb.load_pol_table("lcdm_pol")
    back = ell[2:] * (ell[2:] + 1) * cls_cmb[:, 2:] / (2 * np.pi) * 1e12
    np.testing.assert_allclose(back, dl[:, :1499], rtol=1e-12)  # TT, EE, BB, TE in that order
    # r: lensed + r times the r = 1 tensor table, exactly linear
    _, c01 = cmb.cmb_spectra(300, r=0.01, units="K_CMB")
    _, c0 = cmb.cmb_spectra(300, units="K_CMB")
    _, dt, _ = cmb.load_pol_table("tensor_r1")
    d80 = 80 * 81 / (2 * np.pi) * (c01[2, 80] - c0[2, 80]) * 1e12
    assert d80 == pytest.approx(0.01 * dt[2, 78], rel=1e-12)
    assert d80 == pytest.approx(6.47e-4, rel=1e-2)
    with pytest.raises(ValueError, match="r must be"):
        cmb.cmb_spectra(100, r=-0.1)
    with pytest.raises(ValueError, match="exceeds"):
        cmb.cmb_spectra(2500)
    with pytest.raises(ValueError, match="unknown CMB polarization table"):
        cmb.load_pol_table("bcdm")


def _band_chi(measured, expected, var, lo, hi, width):
    """Largest |band mean - expected| / band sigma over bands of ``width`` multipoles in [lo, hi)."""
    out = []
    for a in range(lo, hi, width):
        sl = slice(a, a + width)
        out.append(abs(np.sum(measured[sl] - expected[sl])) / np.sqrt(np.sum(var[sl])))
    return max(out)


def test_cmb_realisation_spectra_within_cosmic_variance():
    lmax = 400
    sky = cmb.cmb_sky_tqu(lmax, seed=11, r=0.1)
    assert sky.polarized and sky.lmax_native == lmax
    _, cls = cmb.cmb_spectra(lmax, r=0.1)
    tt, ee, bb, te = cls
    meas = hp.alm2cl(sky.alm_teb(lmax))  # TT, EE, BB, TE, EB, TB
    nu = 2 * np.arange(lmax + 1) + 1.0
    var = {"TT": 2 * tt**2 / nu, "EE": 2 * ee**2 / nu, "BB": 2 * bb**2 / nu, "TE": (te**2 + tt * ee) / nu,
           "EB": ee * bb / nu, "TB": tt * bb / nu}
    expected = {"TT": tt, "EE": ee, "BB": bb, "TE": te, "EB": 0 * tt, "TB": 0 * tt}
    for k, name in enumerate(("TT", "EE", "BB", "TE", "EB", "TB")):
        chi = _band_chi(meas[k], expected[name], var[name], 2, lmax + 1, 20)
        assert chi < 4.0, (name, chi)  # 20 bands x 6 spectra: 4 sigma
    # deterministic from the seed, and another seed differs
    np.testing.assert_array_equal(cmb.cmb_sky_tqu(lmax, seed=11, r=0.1).alm_teb(lmax), sky.alm_teb(lmax))
    other = cmb.cmb_sky_tqu(lmax, seed=12).alm_teb(lmax)  # another realisation: differs at the size of the a_lm
    assert np.max(np.abs(other - sky.alm_teb(lmax))) > 0.1 * np.max(np.abs(sky.alm_teb(lmax)))
    assert cmb.cmb_sky_tqu(nside=8).lmax_native == 23 and cmb.cmb_sky_tqu(nside=1024).lmax_native == 2000
    with pytest.raises(ValueError, match="lmax or nside"):
        cmb.cmb_sky_tqu()


def test_gaussian_teb_alm_construction():
    lmax = 10
    tt, ee, bb = np.full(lmax + 1, 4.0), np.full(lmax + 1, 1.0), np.full(lmax + 1, 0.25)
    te = np.full(lmax + 1, 1.2)
    teb = gaussian_teb_alm(np.array([tt, ee, bb, te]), np.random.default_rng(0))
    rng = np.random.default_rng(0)
    z = [gaussian_alm(np.ones(lmax + 1), rng) for _ in range(3)]
    np.testing.assert_allclose(teb[0], 2.0 * z[0], rtol=1e-15)
    np.testing.assert_allclose(teb[1], 0.6 * z[0] + np.sqrt(1.0 - 0.36) * z[1], rtol=1e-14)
    np.testing.assert_allclose(teb[2], 0.5 * z[2], rtol=1e-15)
    with pytest.raises(ValueError, match="TE\\^2 exceeds"):
        gaussian_teb_alm(np.array([tt, ee, bb, 3 * te]), np.random.default_rng(0))
    with pytest.raises(ValueError, match="shape"):
        gaussian_teb_alm(np.array([tt, ee, bb]), np.random.default_rng(0))


# ------------------------------------------------------------ unit conversion

def test_rj_factor_at_30ghz():
    x = H * 30e9 / (KB * 2.7255)
    g = x**2 * np.exp(x) / np.expm1(x) ** 2
    assert units.planck_x(30.0) == pytest.approx(x, rel=1e-12)
    assert units.rj_over_cmb(30.0) == pytest.approx(g, abs=1e-6)
    assert abs(units.rj_over_cmb(30.0) - 0.97707) < 1e-5
    assert units.rj_over_cmb(1e-3) == pytest.approx(1.0, abs=1e-9)  # RJ limit


@pytest.mark.parametrize("model", sorted(cmb.MODELS))
def test_cmb_cl_units_and_table_consistency(model):
    ell_t, dl, _ = cmb.load_table(model)
    ell, cl_cmb = cmb.cmb_cl(model, 1500, units="K_CMB")
    _, cl_rj = cmb.cmb_cl(model, 1500, units="K_RJ", frequency_ghz=30.0)
    assert ell.size == 1501 and cl_cmb[0] == cl_cmb[1] == 0.0
    back = ell[2:] * (ell[2:] + 1) * cl_cmb[2:] / (2 * np.pi) * 1e12
    np.testing.assert_allclose(back, dl[:1499], rtol=1e-12)
    np.testing.assert_allclose(cl_rj[2:], cl_cmb[2:] * units.rj_over_cmb(30.0) ** 2, rtol=1e-12)


def test_cmb_cl_rejects_bad_input():
    with pytest.raises(ValueError, match="unknown CMB model"):
        cmb.cmb_cl("ocdm", 100)
    with pytest.raises(ValueError, match="exceeds"):
        cmb.cmb_cl("lcdm", 3000)
    with pytest.raises(ValueError, match="units"):
        cmb.cmb_cl("lcdm", 100, units="mK")


# ---------------------------------------------------------------- foregrounds
# C_l here are 1e-15..1e-10 K^2: every pytest.approx below carries abs=0, since approx's default absolute
# tolerance of 1e-12 would otherwise accept any such value (even 0) and the rel= given would check nothing.

def _gauss_bl(fwhm_rad, ell):
    sigma = fwhm_rad / np.sqrt(8.0 * np.log(2.0))
    return np.exp(-0.5 * ell * (ell + 1) * sigma**2)


def test_free_free_amplitude_by_hand():
    # sigma^2 = sum_{l>=2} (2l+1)/4pi A (l/10)^-3 B_l^2 (7 deg), sigma = 5.3 uK at 53 GHz
    ell = np.arange(2, 4001)
    s = np.sum((2 * ell + 1) / (4 * np.pi) * (ell / 10.0) ** -3 * _gauss_bl(np.radians(7.0), ell) ** 2)
    a = (5.3e-6) ** 2 / s
    assert fg.FREE_FREE.amplitude_k2 == pytest.approx(a, rel=1e-6, abs=0)
    # C_20 at 30 GHz: A (20/10)^-3 (30/53)^(2 * -2.15)
    assert fg.FREE_FREE.cl(20, 30.0) == pytest.approx(a * 2.0**-3 * (30 / 53) ** -4.3, rel=1e-6, abs=0)
    assert fg.FREE_FREE.rms(7 * 60.0) == pytest.approx(5.3e-6, rel=1e-9, abs=0)


def test_synchrotron_scaling_by_hand():
    s = fg.SYNCHROTRON
    assert s.cl(5, 30.0) / s.cl(50, 30.0) == pytest.approx(10.0**3, rel=1e-12)
    assert s.cl(10, 60.0) / s.cl(10, 30.0) == pytest.approx(2.0**-6, rel=1e-12)  # (nu^-3)^2
    assert s.cl(0, 30.0) == 0.0
    # the dipole is kept (only the monopole is excluded): C_1 = A (1/10)^-3 (30/31.5)^-6
    assert s.cl(1, 30.0) == pytest.approx(s.amplitude_k2 * 1e3 * (30 / 31.5) ** -6, rel=1e-12, abs=0)


def test_dust_modified_blackbody_by_hand():
    def t_rj(nu_ghz):  # I ∝ nu^1.9 B_nu(18 K);  T_RJ = I c^2 / (2 k nu^2)
        nu = nu_ghz * 1e9
        b = 2 * H * nu**3 / C**2 / np.expm1(H * nu / (KB * 18.0))
        return nu**1.9 * b * C**2 / (2 * KB * nu**2)

    ratio = t_rj(30.0) / t_rj(90.0)
    assert fg.THERMAL_DUST.sed(30.0) == pytest.approx(ratio, rel=1e-10)
    assert 0.13 < ratio < 0.14
    d = fg.THERMAL_DUST
    assert d.cl(100, 30.0) == pytest.approx(d.amplitude_k2 * 10.0**-3 * ratio**2, rel=1e-10, abs=0)


def test_foreground_validation():
    with pytest.raises(ValueError, match="spectral law"):
        fg.Foreground("x", 1.0, 10.0, -3.0, 30.0, "grey", 0.0)
    with pytest.raises(ValueError, match="t_dust_k"):
        fg.Foreground("x", 1.0, 10.0, -3.0, 30.0, "modified_blackbody", 1.5)
    with pytest.raises(ValueError, match="amplitude"):
        fg.Foreground("x", -1.0, 10.0, -3.0, 30.0, "power_law", 0.0)


# -------------------------------------------------------------- point sources

def test_db_dt_at_30ghz():
    assert fg.db_dt_rj(30.0) == pytest.approx(2 * KB * (30e9) ** 2 / C**2 / 1e-26, rel=1e-12)
    assert fg.db_dt_rj(30.0) == pytest.approx(2.7651e7, rel=1e-4)


@pytest.mark.parametrize("gamma", [1.5, 2.0, 2.5, 2.8])
@pytest.mark.parametrize("s_cut", [1.0, 0.1])
def test_poisson_numeric_matches_closed_form(gamma, s_cut):
    k = 15.0
    num = fg.poisson_cl(lambda s: k * s**-gamma, s_cut, s_min_jy=1e-7)
    closed = fg.poisson_cl_power_law(k, gamma, s_cut, s_min_jy=1e-7)
    assert num == pytest.approx(closed, rel=1e-8, abs=0)


def test_poisson_broken_power_law_numeric():
    # counts Euclidean above 0.1 Jy, flatter (gamma = 1.8) below, continuous at 0.1 Jy
    k, s_b = 15.0, 0.1

    def dnds(s):
        return np.where(s > s_b, k * s**-2.5, k * s_b**-2.5 * (s / s_b) ** -1.8)

    num = fg.poisson_cl(dnds, 1.0, s_min_jy=1e-9)
    hi = fg.poisson_cl_power_law(k, 2.5, 1.0, s_min_jy=s_b)
    lo = fg.poisson_cl_power_law(k * s_b**-2.5 * s_b**1.8, 1.8, s_b, s_min_jy=1e-9)
    assert num == pytest.approx(hi + lo, rel=1e-6, abs=0)


def test_radio_counts_values():
    c = fg.RADIO_COUNTS_30GHZ
    d = fg.db_dt_rj(30.0)
    assert c.cl(1.0) == pytest.approx(2 * 15.0 * 1.0**0.5 / d**2, rel=1e-12, abs=0)
    assert c.cl(1.0) == pytest.approx(3.92e-14, rel=2e-3, abs=0)
    assert c.cl(0.1) == pytest.approx(1.24e-14, rel=2e-3, abs=0)
    assert c.cl(1.0, units="K_CMB") == pytest.approx(c.cl(1.0) / units.rj_over_cmb(30.0) ** 2, rel=1e-12, abs=0)
    # the counts themselves: dN/dS = k S^-gamma (S^2.5 dN/dS = 15 Jy^1.5 / sr), and their numerical integral is
    # the closed form 2 k (sqrt(S_cut) - sqrt(S_min)) / (dB/dT)^2 (quadrature to 1e-10)
    assert c.dnds(0.25) == pytest.approx(15.0 * 0.25 ** -2.5, rel=1e-14, abs=0)  # 480 per Jy per sr
    assert fg.poisson_cl(c.dnds, 1.0, s_min_jy=1e-8) == pytest.approx(
        2 * 15.0 * (1.0 - 1e-4) / d**2, rel=1e-8, abs=0)


# ------------------------------------------------------------------- helpers

@pytest.mark.parametrize("ell", [0, 10, 100, 300])
def test_beam_smooth_33arcmin(ell):
    cl = np.ones(501)
    b2 = fg.beam_smooth(cl, 33.0)
    assert b2[ell] == pytest.approx(_gauss_bl(np.radians(33 / 60), ell) ** 2, rel=1e-10)


def test_delta_t():
    assert delta_t(10, 4 * np.pi / 210.0) == pytest.approx(1.0)
    ell, cl = cmb.cmb_cl("lcdm", 300, units="K_CMB")
    # delta T_l^2 = l(2l+1)C_l/4pi ~ D_l (l+1/2)/(l+1) ...: at l = 220, close to sqrt(D_l)
    assert delta_t(220, cl[220]) * 1e6 == pytest.approx(np.sqrt(5727.9 * 220.5 / 221.0), rel=1e-3)


def test_cmb_spectra_reach_the_tables_last_multipole_and_no_further():
    """cmb_spectra covers l = 0 .. 2000 (the tables' last row) and refuses 2001 with its own message."""
    ell, cls = cmb.cmb_spectra(2000)
    assert ell[-1] == 2000 and np.all(cls[:, 2000] != 0.0)
    with pytest.raises(ValueError, match="exceeds"):
        cmb.cmb_spectra(2001)
