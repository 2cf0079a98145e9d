"""The comparison of GSC with the other systematics and the foregrounds (paper Sect. 5, Figs. 9-12).

One small end-to-end run (GSC on 36 x 72 samples, beam distortion and
destriping on 4 deg steps) writes the table and the four figures.  The model
rows (CMB, white noise, synchrotron, free-free, dust, radio sources) are
recomputed here from the formulas of ``gsc_harmonic.models.foregrounds`` and
the paper (Sect. 5.2), with SI constants and a Gaussian window written out;
the 1/f rows (a simulation) are checked against the white-noise floor
NET / sqrt(t_pix) of the run's own hit map and the 1/f knee.  The GSC,
Galaxy and beam-distortion rows are simulations checked elsewhere
(test_spectra, test_beam_distortion); here only their presence.
"""
import json
import math

import healpy as hp
import numpy as np
import pytest
from scipy import integrate

from gsc_harmonic.conventions import frames_to_euler
from gsc_harmonic.models.cmb import cmb_cl
from gsc_harmonic.models.instrument import LFI30
from gsc_harmonic.pipeline.comparison_run import run_comparison
from gsc_harmonic.systematics.beam_distortion import DistortionConfig
from gsc_harmonic.systematics.comparison import (
    ELL_BINS,
    ComparisonConfig,
    binned_delta_t,
    theory_rows,
)
from gsc_harmonic.systematics.destriping_experiment import DestripingConfig
from gsc_harmonic.systematics.noise import PAPER_ERA
from gsc_harmonic.units import JULIAN_YEAR_S

# SI (2019 exact values) and the jansky, written out so the rows do not check themselves
K_B, H_PLANCK, C_LIGHT, JY = 1.380649e-23, 6.62607015e-34, 299792458.0, 1e-26

SMALL = ComparisonConfig(
    distortion=DistortionConfig(n_spin=90, n_samples=90, lmax=63),
    destriping=DestripingConfig(beam=DistortionConfig(n_spin=90, n_samples=90, lmax=63)),
    gsc_overrides=("scan.n_spin=36", "scan.n_samples=72", "engine.lmax=[95,95,63]", "engine.kmax=[8,16,16]",
                   "sky.nside=64"))

ROWS = ["gsc_intermediate", "gsc_intermediate_cut", "gsc_far", "gsc_far_cut", "gsc_total", "gsc_total_cut",
        "galaxy_main", "galaxy_main_cut", "beam_distortion", "one_over_f_raw", "one_over_f_destriped",
        "white_1", "white_4", "cmb", "synchrotron", "free_free", "dust", "radio_1jy", "radio_100mjy"]


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    return out, run_comparison(out, progress=False, config=SMALL)


def _rms_bins(dt):
    ell = np.arange(dt.size)
    return [math.sqrt(np.mean(dt[lo:hi + 1] ** 2)) * 1e6 for lo, hi in ELL_BINS if lo <= ell[-1]]


def test_table_has_every_row_and_column(result):
    _, res = result
    table = res["table"]
    assert table["bins"] == [list(b) for b in ELL_BINS]
    assert [r["key"] for r in table["rows"]] == ROWS
    for r in table["rows"]:
        vals = r["delta_t_uK"]
        assert len(vals) == len(ELL_BINS)
        for (lo, _), v in zip(ELL_BINS, vals):
            if lo <= r["lmax"]:  # the bin is (at least partly) inside the curve
                assert v is not None and math.isfinite(v) and v > 0, (r["key"], lo, v)
            else:
                assert v is None, (r["key"], lo, v)
    model = {r["key"]: r for r in table["rows"] if r["kind"] in ("cmb", "foreground", "noise")
             and not r["key"].startswith("one_over_f")}
    assert all(None not in r["delta_t_uK"] for r in model.values())  # model rows reach l = 1000
    assert all(r["beam_smoothed_33arcmin"] == (r["kind"] in ("cmb", "foreground")) for r in model.values())


def test_cmb_and_white_rows_are_the_formulas(result):
    _, res = result
    rows = {r["key"]: r["delta_t_uK"] for r in res["table"]["rows"]}
    ell = np.arange(1001)
    _, cl = cmb_cl("scdm_n0.9", 1000, units="K_RJ")
    sigma = math.radians(33.0 / 60.0) / math.sqrt(8.0 * math.log(2.0))
    b2 = np.exp(-ell * (ell + 1.0) * sigma ** 2)  # 33' Gaussian window b_l^2
    cmb = np.sqrt(ell * (2 * ell + 1) * cl * b2 / (4 * np.pi))
    np.testing.assert_allclose(rows["cmb"], _rms_bins(cmb), rtol=1e-9)
    for n in (1, 4):
        c_n = 4 * np.pi * (232e-6 / math.sqrt(n)) ** 2 / JULIAN_YEAR_S  # uniform full-mission white noise, K^2
        white = np.sqrt(ell * (2 * ell + 1) * c_n / (4 * np.pi))  # not beam-smoothed (paper Sect. 5.2)
        np.testing.assert_allclose(rows[f"white_{n}"], _rms_bins(white), rtol=1e-12)
    assert LFI30.net_k_sqrt_s == pytest.approx(232e-6)


def _gauss_b2(ell, fwhm_deg):
    """Gaussian beam window b_l^2 = exp(-l (l + 1) sigma^2), sigma = FWHM / sqrt(8 ln 2)."""
    sig = math.radians(fwhm_deg) / math.sqrt(8.0 * math.log(2.0))
    return np.exp(-ell * (ell + 1.0) * sig ** 2)


def _sed_rj(nu, nu0, beta, t_dust=None):
    """T_RJ(nu) / T_RJ(nu0): a power law, or a modified blackbody (nu/nu0)^(beta+1) (e^x0 - 1)/(e^x - 1)."""
    if t_dust is None:
        return (nu / nu0) ** beta
    x, x0 = (H_PLANCK * f * 1e9 / (K_B * t_dust) for f in (nu, nu0))
    return (nu / nu0) ** (beta + 1.0) * math.expm1(x0) / math.expm1(x)


def test_foreground_and_radio_rows_are_the_formulas(result):
    # models.foregrounds: C_l = A (l/10)^-3 [T_RJ(30)/T_RJ(nu0)]^2, A such that the rms in a 7 deg
    # Gaussian beam at nu0, sqrt(sum_{l=2}^{4000} (2l+1)/4pi C_l b_l^2), is the anchor sigma; radio
    # sources: Euclidean counts S^2.5 dN/dS = 15 Jy^1.5/sr below S_cut give the white
    # C_l = 2 k sqrt(S_cut) / (2 k_B nu^2 / c^2)^2; all smoothed by the 33' window (paper Sect. 5.2).
    # Same double-precision formulas in another order: rtol 1e-9.
    _, res = result
    rows = {r["key"]: r["delta_t_uK"] for r in res["table"]["rows"]}
    ell = np.arange(1001)
    b2 = _gauss_b2(ell, 33.0 / 60.0)
    l_n = np.arange(2, 4001)
    unit_rms2 = np.sum((l_n / 10.0) ** -3.0 * (2 * l_n + 1) / (4 * np.pi) * _gauss_b2(l_n, 7.0))
    for key, sigma_k, nu0, beta, t_dust in (("synchrotron", 11e-6, 31.5, -3.0, None),
                                            ("free_free", 5.3e-6, 53.0, -2.15, None),
                                            ("dust", 2.5e-6, 90.0, 1.9, 18.0)):
        cl = np.zeros(ell.size)
        cl[1:] = sigma_k ** 2 / unit_rms2 * (ell[1:] / 10.0) ** -3.0 * _sed_rj(30.0, nu0, beta, t_dust) ** 2
        dt = np.sqrt(ell * (2 * ell + 1) * cl * b2 / (4 * np.pi))
        np.testing.assert_allclose(rows[key], _rms_bins(dt), rtol=1e-9, err_msg=key)
    db_dt = 2 * K_B * 30e9 ** 2 / C_LIGHT ** 2 / JY       # Jy/sr per K_RJ at 30 GHz: 2.7651e7
    assert db_dt == pytest.approx(2.7651e7, rel=1e-4)
    for key, s_cut, cl_doc, dt1000_doc in (("radio_1jy", 1.0, 3.92e-14, 79), ("radio_100mjy", 0.1, 1.24e-14, 44)):
        cl = 2 * 15.0 * math.sqrt(s_cut) / db_dt ** 2
        # the numbers models.foregrounds quotes, to the digits it shows
        assert cl == pytest.approx(cl_doc, abs=0.005e-14)
        assert math.sqrt(1000 * 2001 * cl / (4 * np.pi)) * 1e6 == pytest.approx(dt1000_doc, abs=0.5)
        dt = np.sqrt(ell * (2 * ell + 1) * np.where(ell >= 1, cl, 0.0) * b2 / (4 * np.pi))
        np.testing.assert_allclose(rows[key], _rms_bins(dt), rtol=1e-9, err_msg=key)


def _destriping_white_cl():
    """White-noise C_l (K^2) of the destriping run's map at the full mission, from its hit map.

    A circle sample is the mean of n_spins samples at f_s = n_samples / spin: it integrates
    t = ring_dwell / n_samples seconds, so pixel p (hits h_p) has sigma_p^2 = NET^2 / (h_p t).
    On the full sky (every pixel observed here) E[C_l] = Omega_pix <sigma_p^2>, and the table
    scales it to the mission by T_sim / T_mission.
    """
    cfg = SMALL.destriping
    nside = cfg.beam.output_nside()
    pt = frames_to_euler(cfg.geometry().beam_frames(coord="G"))
    hits = np.bincount(hp.ang2pix(nside, pt[..., 0].ravel(), pt[..., 1].ravel()), minlength=hp.nside2npix(nside))
    assert hits.min() > 0  # full sky: no mask correction needed
    t_sample = cfg.ring_dwell_s / cfg.beam.n_samples
    cl = 4 * np.pi / hits.size * np.mean(cfg.noise.net ** 2 / (hits * t_sample))
    return cl * cfg.beam.n_spin * cfg.ring_dwell_s / JULIAN_YEAR_S


def test_one_over_f_rows_against_white_floor_and_knee(result):
    _, res = result
    rows = {r["key"]: r for r in res["table"]["rows"]}
    raw, dstr = (np.array(rows[k]["delta_t_uK"][:4]) for k in ("one_over_f_raw", "one_over_f_destriped"))
    lmax = rows["one_over_f_raw"]["lmax"]
    assert lmax == 23 and rows["one_over_f_destriped"]["lmax"] == lmax  # 3 nside - 1, nside 8: bins 2-3 .. 16-31
    ell = np.arange(lmax + 1)
    white = np.array(_rms_bins(np.sqrt(ell * (2 * ell + 1) * _destriping_white_cl() / (4 * np.pi))))
    # After one offset per circle, what is left above white is 1/f inside a circle, which the
    # 60-spin average passes only near the spin harmonics m / 60 s, where the 1/f-to-white
    # ratio is f_knee / (m f_spin) <= 0.046 * 60 = 2.76: C_l / C_white in [1, 1 + 2.76] at the top
    # bin (l 16-23), less 5 sigma of a C_l average over its sum(2l+1) = 320 modes, rel. std sqrt(2/320)
    knee = PAPER_ERA.f_knee * SMALL.destriping.spin_period_s
    n_modes = np.sum(2 * ell[16:] + 1)
    lo, hi = 1 - 5 * math.sqrt(2 / n_modes), 1 + knee
    assert math.sqrt(lo) < dstr[-1] / white[-1] < math.sqrt(hi), (dstr[-1], white[-1])
    # Before destriping the ring offsets dominate: a ring's 3600 s mean of the 1/f part has a
    # variance (from the 1/f PSD 2 NET^2 f_knee / f, flat below 1 / T_sim) many times that of
    # one circle sample's white noise, so the raw map is far above white in every bin
    net, fk = PAPER_ERA.net, PAPER_ERA.f_knee
    dwell, t_sim = SMALL.destriping.ring_dwell_s, SMALL.destriping.simulated_time_s
    offset_var = sum(integrate.quad(lambda f: 2 * net ** 2 * fk / max(f, 1 / t_sim) * np.sinc(f * dwell) ** 2,
                                    a, b, limit=500)[0] for a, b in ((0, 1 / t_sim), (1 / t_sim, 20 / dwell)))
    circle_white_var = net ** 2 / (dwell / SMALL.destriping.beam.n_samples)
    assert offset_var / circle_white_var > 10  # 16.9
    assert np.all(raw > 2 * white) and np.all(raw > dstr), (raw, dstr, white)


def test_binning_statistic():
    ell = np.arange(10)
    dt = np.arange(10.0)
    assert binned_delta_t(ell, dt, [(2, 3), (8, 12), (20, 30)]) == pytest.approx(
        [math.sqrt((4 + 9) / 2), math.sqrt((64 + 81) / 2), None])
    # a theory row is the same function as its formula at l = 1000 too
    rows = {r.key: r for r in theory_rows(1000)}
    assert rows["radio_1jy"].delta_t[1000] > rows["radio_100mjy"].delta_t[1000] > 0


def test_files_written(result):
    out, res = result
    for name in ("fig09_gsc_spectra", "fig10_beam_distortion", "fig11_destriping", "fig12_astrophysical"):
        path = res["paths"][name]
        assert path.exists() and path.stat().st_size > 10_000 and path.read_bytes()[:4] == b"\x89PNG"
    js = json.loads((out / "comparison.json").read_text())
    assert [r["key"] for r in js["table"]["rows"]] == ROWS
    md = (out / "comparison.md").read_text()
    assert md.count("\n|") >= len(ROWS) + 1 and "l 512-1000" in md
    assert js["runs"]["beam_distortion"]["rms_difference_K"] > 0
    assert js["runs"]["destriping"]["mission_scale"] == pytest.approx(90 * 3600 / JULIAN_YEAR_S)
