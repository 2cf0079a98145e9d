"""systematics.comparison: which curve goes into which row, on hand-made inputs (no simulation).

Each input curve is a distinct constant, so a row built from the wrong curve (the uncut spectrum in a
cut row, the noise-only destriping in the "after destriping" row) or with the wrong scale shows.
"""
from types import SimpleNamespace

import numpy as np
import pytest

from gsc_harmonic.analysis.gsc_spectra import SpectraSet
from gsc_harmonic.analysis.spectra import delta_t
from gsc_harmonic.systematics.comparison import comparison_rows, comparison_table, gsc_rows, theory_rows

CUT = ", |b| >= 30 deg"


def _spectra():
    ell = np.arange(8)
    names = ["intermediate", "far", "GSC"]
    spectra = {}
    for i, n in enumerate(names):
        spectra[n] = np.full(8, 1.0 + i)          # uncut: 1, 2, 3
        spectra[n + CUT] = np.full(8, 10.0 + i)   # cut: 10, 11, 12
    refs = {"Galaxy (main pattern)": np.full(8, 20.0), "Galaxy (main)" + CUT: np.full(8, 30.0)}
    return SpectraSet(ell=ell, spectra=spectra, references=refs, cmb=np.zeros(8))


def test_gsc_rows_take_the_cut_curves_for_the_cut_rows():
    rows = {r.key: r for r in gsc_rows(_spectra(), 30.0)}
    want = {"gsc_intermediate": 1.0, "gsc_far": 2.0, "gsc_total": 3.0,
            "gsc_intermediate_cut": 10.0, "gsc_far_cut": 11.0, "gsc_total_cut": 12.0,
            "galaxy_main": 20.0, "galaxy_main_cut": 30.0}
    assert set(rows) == set(want)
    for key, v in want.items():
        np.testing.assert_array_equal(rows[key].delta_t, v, err_msg=key)
    assert rows["galaxy_main"].tag == "WG" and rows["galaxy_main_cut"].tag == "CG"  # paper Fig. 12 labels
    assert rows["gsc_total_cut"].label == "GSC total" + CUT


def test_one_over_f_rows_use_the_sky_destriping_scaled_to_the_mission():
    # "after destriping" is the fit on sky + noise (the paper's case) when there is one; the rows are
    # delta T of C_l x T_sim / T_mission (here 0.25: C_l 4 -> 1, 8 -> 2, 16 -> 4)
    ell = np.arange(8)
    distortion = SimpleNamespace(config=SimpleNamespace(axis_ratio=1.3, n_spin=4, n_samples=4), ell=ell,
                                 cl_difference=np.full(8, 2.0), nside=2)
    destriping = SimpleNamespace(ell=ell, mission_scale=0.25,
                                 cl={"raw": np.full(8, 16.0), "destriped": np.full(8, 8.0),
                                     "destriped, noise only": np.full(8, 4.0)})
    rows = {r.key: r for r in comparison_rows(_spectra(), distortion, destriping, lmax_theory=20)}
    np.testing.assert_allclose(rows["one_over_f_raw"].delta_t, delta_t(ell, np.full(8, 4.0)), rtol=1e-15)
    np.testing.assert_allclose(rows["one_over_f_destriped"].delta_t, delta_t(ell, np.full(8, 2.0)), rtol=1e-15)
    np.testing.assert_allclose(rows["beam_distortion"].delta_t, delta_t(ell, np.full(8, 2.0)), rtol=1e-15)
    # without a sky fit, the noise-only one
    del destriping.cl["destriped"]
    rows = {r.key: r for r in comparison_rows(_spectra(), distortion, destriping, lmax_theory=20)}
    np.testing.assert_allclose(rows["one_over_f_destriped"].delta_t, delta_t(ell, np.full(8, 1.0)), rtol=1e-15)


def test_theory_rows_white_noise_of_one_and_four_receivers():
    # C_N = 4 pi NET^2 / (n T_mission): four receivers are 1/2 the delta T of one; Fig. 12's "N" is the four
    rows = {r.key: r for r in theory_rows(20)}
    assert rows["white_1"].tag == "" and rows["white_4"].tag == "N"
    np.testing.assert_allclose(rows["white_4"].delta_t[1:], 0.5 * rows["white_1"].delta_t[1:], rtol=1e-12)


def test_table_in_micro_kelvin():
    # 1 K of delta T in the row is 1e6 uK in the table (rms over a bin of a constant curve is that constant)
    row = SimpleNamespace(key="x", label="x", kind="noise", tag="", smoothed=False, source="",
                          ell=np.arange(4), delta_t=np.full(4, 2.0e-6))
    t = comparison_table([row], bins=((0, 1), (2, 3), (4, 9)))
    assert t["rows"][0]["delta_t_uK"] == [pytest.approx(2.0, rel=1e-12), pytest.approx(2.0, rel=1e-12), None]
    assert t["rows"][0]["lmax"] == 3
