"""Tests of the sky constructors: FITS reader, schematic skies, synthetic Galaxy, random skies."""
from __future__ import annotations

import logging

import healpy as hp
import numpy as np
import pytest
from astropy.io import fits

from gsc_harmonic.sky.base import Sky, resize_alm
from gsc_harmonic.sky.fits import check_fits_sky_file, read_fits_sky, unit_to_kelvin
from gsc_harmonic.sky.galaxy import PAPER_STATISTICS, galaxy30, galaxy_statistics
from gsc_harmonic.sky.random import alm_rms, bandlimited_sky, gaussian_teb_alm
from gsc_harmonic.sky.schematic import profile, slab_ecliptic, slab_galactic, spot_ngp


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20010101)


@pytest.fixture(scope="module")
def galaxy() -> Sky:
    return galaxy30()


# ---------------------------------------------------------------- galaxy30 --

@pytest.mark.parametrize("key", sorted(PAPER_STATISTICS))
def test_galaxy_calibration_matches_paper_statistics(galaxy, key):
    """Calibration check, not a prediction: the amplitudes were fitted to these statistics (sky/galaxy.py)."""
    # Paper Sect. 2.3 targets; the calibration puts seed 1234 within 6 %,
    # the test allows +-20 % (the calibration's stated tolerance).
    stats = galaxy_statistics(galaxy, nside=128)
    target = PAPER_STATISTICS[key]
    assert abs(stats[key] / target - 1.0) < 0.20, (key, stats[key], target)


def test_galaxy_is_alm_defined_positive_and_peaks_at_galactic_centre(galaxy):
    assert galaxy.nside_native is None and galaxy.lmax_native == 3 * 128 - 1
    m = galaxy.map(128)
    assert m.min() > 0.0
    lon, lat = hp.pix2ang(128, int(np.argmax(m)), lonlat=True)
    # peak within 2 deg of (l, b) = (0, 0)
    assert np.degrees(hp.rotator.angdist([lon, lat], [0.0, 0.0], lonlat=True)[0]) < 2.0
    # thin disk: the |b| < 2 deg band is far brighter than high latitudes
    _, b = hp.pix2ang(128, np.arange(m.size), lonlat=True)
    assert np.median(m[np.abs(b) < 2.0]) > 5.0 * np.median(m[np.abs(b) > 30.0])


def test_galaxy_power_falls_steeply(galaxy):
    cl = hp.alm2cl(galaxy.alm(383))
    band = [cl[lo:lo + 10].mean() for lo in (10, 50, 100, 200)]
    assert all(a > b for a, b in zip(band, band[1:]))
    assert band[2] < 1.0e-2 * band[0]  # falls by > 100 between l ~ 15 and l ~ 105


def test_galaxy_deterministic_and_seed_dependent(galaxy):
    again = galaxy30(seed=1234)
    np.testing.assert_array_equal(again.alm(383), galaxy.alm(383))
    other = galaxy30(seed=1)
    diff = np.abs(other.map(128) - galaxy.map(128))
    assert diff.max() > 1.0e-5  # the random structure differs by > 10 uK somewhere
    # another seed is statistically the same Galaxy: within +-35 % of the paper (also a calibration check:
    # seeds 1..7 were in the fit, with weight 1; sky/galaxy.py)
    stats = galaxy_statistics(other)
    for key, target in PAPER_STATISTICS.items():
        assert abs(stats[key] / target - 1.0) < 0.35, (key, stats[key], target)


def test_galaxy_statistics_of_plain_map():
    m = np.full(hp.nside2npix(8), 0.5e-3)
    m[:10] = 3.0e-3
    stats = galaxy_statistics(m)
    pix_deg2 = 41252.96124941928 / m.size
    assert stats["area_above_2mK_deg2"] == pytest.approx(10 * pix_deg2)
    assert stats["area_above_1mK_deg2"] == pytest.approx(10 * pix_deg2)
    assert stats["median_K"] == 0.5e-3 and stats["max_K"] == 3.0e-3
    with pytest.raises(ValueError, match="12\\*nside"):
        galaxy_statistics(np.ones(100))


# -------------------------------------------------------------- schematic --

def test_spot_ngp():
    nside, r = 128, 5.0
    sky = spot_ngp(nside, radius_deg=r, amplitude_K=2.0)
    m = sky.map(nside)
    theta, _ = hp.pix2ang(nside, np.arange(m.size))
    north = hp.ang2pix(nside, 0.0, 0.0)
    south = hp.ang2pix(nside, np.pi, 0.0)
    assert m[north] == m.max() == 2.0
    assert m[south] == 0.0
    # azimuthal symmetry about the pole: constant on each ring
    for ring_theta in np.unique(theta)[:40]:
        vals = m[theta == ring_theta]
        assert np.ptp(vals) == 0.0
    # area of the cap 2 pi (1 - cos r), within the pixel discretisation (10 %)
    area = np.count_nonzero(m) * hp.nside2pixarea(nside)
    assert area == pytest.approx(2 * np.pi * (1 - np.cos(np.radians(r))), rel=0.05)  # 2.7 % short at nside 128


def test_slab_galactic_symmetries():
    nside = 32
    m = slab_galactic(nside, half_width_deg=10.0).map(nside)
    theta, phi = hp.pix2ang(nside, np.arange(m.size))
    mirror = hp.ang2pix(nside, np.pi - theta, phi)
    np.testing.assert_array_equal(m, m[mirror])  # b -> -b
    for t in np.unique(theta):  # independent of longitude
        assert np.ptp(m[theta == t]) == 0.0
    b = 90.0 - np.degrees(theta)
    assert np.all(m[np.abs(b) <= 10.0] == 1.0) and np.all(m[np.abs(b) > 10.0] == 0.0)


def test_slab_ecliptic_symmetric_under_latitude_flip():
    nside, w = 64, 5.0
    m = slab_ecliptic(nside, half_width_deg=w).map(nside)
    vec_g = np.asarray(hp.pix2vec(nside, np.arange(m.size)))
    vec_e = np.asarray(hp.Rotator(coord=["G", "E"])(vec_g))
    beta = np.degrees(np.arcsin(vec_e[2]))
    assert np.all(m[np.abs(beta) < w - 0.01] == 1.0) and np.all(m[np.abs(beta) > w + 0.01] == 0.0)
    flipped_g = np.asarray(hp.Rotator(coord=["E", "G"])(vec_e * np.array([[1.0], [1.0], [-1.0]])))
    partner = hp.vec2pix(nside, *flipped_g)
    away = np.abs(np.abs(beta) - w) > 2.0 * np.degrees(hp.nside2resol(nside))
    np.testing.assert_array_equal(m[away], m[partner[away]])
    # the ecliptic poles, seen in galactic coordinates, are cold
    for pole in (+1.0, -1.0):
        pg = hp.Rotator(coord=["E", "G"])([0.0, 0.0, pole])
        assert m[hp.vec2pix(nside, *pg)] == 0.0


def test_schematic_edges_and_smoothing():
    x = np.radians(np.array([0.0, 4.0, 5.0, 6.0, 10.0]))
    prof = profile(x, np.radians(5.0), np.radians(2.0))
    np.testing.assert_allclose(prof, [1.0, 1.0, 0.5, 0.0, 0.0], atol=1e-12)
    sky = slab_galactic(32, half_width_deg=10.0, edge_deg=4.0, fwhm_deg=3.0)
    assert sky.nside_native is None and sky.lmax_native == 95
    with pytest.raises(ValueError, match="half_width_deg"):
        slab_ecliptic(32, half_width_deg=-1.0)
    with pytest.raises(ValueError, match="nside"):
        spot_ngp(0)


# ------------------------------------------------------------------ FITS --

NSIDE_RT, LMAX_RT = 32, 40


@pytest.fixture
def galactic_original(rng) -> tuple[np.ndarray, np.ndarray]:
    """A band-limited (lmax 40) galactic sky at nside 32: (alm, map)."""
    sky = bandlimited_sky(LMAX_RT, rng, spectrum=lambda ell: 1.0 / (1.0 + ell) ** 2, amplitude_K=1e-3)
    alm = sky.alm(LMAX_RT)
    return alm, hp.alm2map(alm, NSIDE_RT, lmax=LMAX_RT, pixwin=False)


@pytest.mark.parametrize("frame, header_value", [("E", "E"), ("C", "C"), ("E", "ECLIPTIC"), ("C", "EQUATORIAL")])
def test_fits_round_trip_rotated(tmp_path, galactic_original, frame, header_value):
    alm_g, map_g = galactic_original
    alm_x = hp.Rotator(coord=["G", frame]).rotate_alm(alm_g, lmax=LMAX_RT)
    path = tmp_path / f"sky_{frame}.fits"
    hp.write_map(str(path), hp.alm2map(alm_x, NSIDE_RT, lmax=LMAX_RT, pixwin=False), dtype=np.float64,
                 column_units="K", extra_header=[("COORDSYS", header_value)])
    sky = read_fits_sky(path)
    assert sky.nside_native is None and sky.lmax_native == 2 * NSIDE_RT
    # band-limited at 40 < 2 nside: 10-iteration map2alm (measured 2e-10 of the
    # rms) and the exact rotation reproduce the galactic map to 1e-8 of its rms
    np.testing.assert_allclose(sky.map(NSIDE_RT), map_g, rtol=0, atol=1e-8 * 1e-3)
    np.testing.assert_allclose(sky.alm(LMAX_RT), alm_g, rtol=0, atol=1e-8 * 1e-3)
    # healpy's default 3 iterations: measured 5e-4 of the rms (C), held to 1e-3
    sky3 = read_fits_sky(path, iter=3)
    np.testing.assert_allclose(sky3.map(NSIDE_RT), map_g, rtol=0, atol=1e-3 * 1e-3)


def test_fits_rotation_band_limit_argument(tmp_path, galactic_original):
    # lmax given: the rotated (a_lm-defined) sky is band-limited there, not at the default 2 nside
    alm_g, map_g = galactic_original
    path = tmp_path / "ecl.fits"
    alm_e = hp.Rotator(coord=["G", "E"]).rotate_alm(alm_g, lmax=LMAX_RT)
    hp.write_map(str(path), hp.alm2map(alm_e, NSIDE_RT, lmax=LMAX_RT, pixwin=False), dtype=np.float64,
                 column_units="K", coord="E")
    sky = read_fits_sky(path, lmax=LMAX_RT)
    assert sky.nside_native is None and sky.lmax_native == LMAX_RT
    # the content (band-limited at 40) survives: same 1e-8-of-rms bound as the default band limit
    np.testing.assert_allclose(sky.alm(LMAX_RT), alm_g, rtol=0, atol=1e-8 * 1e-3)
    with pytest.raises(ValueError, match=r"ecl\.fits.*lmax must be >= 0"):
        read_fits_sky(path, lmax=-1)


def test_fits_galactic_is_read_as_is(tmp_path, galactic_original):
    _, map_g = galactic_original
    path = tmp_path / "sky_g.fits"
    hp.write_map(str(path), hp.reorder(map_g, r2n=True), nest=True, coord="G", column_units="mK", dtype=np.float64)
    sky = read_fits_sky(path, coord="galactic", name="mine")
    assert sky.name == "mine" and sky.nside_native == NSIDE_RT
    np.testing.assert_allclose(sky.map(NSIDE_RT), map_g * 1e-3, rtol=1e-15)  # NEST -> RING, mK -> K


def test_fits_frame_from_argument_and_conflicts(tmp_path, galactic_original):
    _, map_g = galactic_original
    bare = tmp_path / "bare.fits"
    hp.write_map(str(bare), map_g, dtype=np.float64, column_units="K")
    with pytest.raises(ValueError, match="bare.fits.*no COORDSYS"):
        read_fits_sky(bare)
    np.testing.assert_array_equal(read_fits_sky(bare, coord="G").map(NSIDE_RT), map_g)
    assert read_fits_sky(bare, coord="ECLIPTIC").nside_native is None  # rotated -> alm-defined
    ecl = tmp_path / "ecl.fits"
    hp.write_map(str(ecl), map_g, dtype=np.float64, column_units="K", coord="E")
    with pytest.raises(ValueError, match=r"ecl\.fits.*COORDSYS='E'.*'G'"):
        read_fits_sky(ecl, coord="G")
    with pytest.raises(ValueError, match="unknown coord argument"):
        read_fits_sky(ecl, coord="X")


def test_fits_bad_pixels(tmp_path):
    nside = 8
    m = np.full(hp.nside2npix(nside), 2.0)
    m[[0, 5]] = hp.UNSEEN
    m[7] = np.nan
    m[9] = 4.0
    path = tmp_path / "holes.fits"
    hp.write_map(str(path), m, dtype=np.float64, coord="G", column_units="K")
    with pytest.raises(ValueError, match=r"holes\.fits.*3 of 768 pixels"):
        read_fits_sky(path)
    zero = read_fits_sky(path, fill="zero").map(nside)
    assert zero[0] == zero[5] == zero[7] == 0.0 and zero[9] == 4.0
    mean = read_fits_sky(path, fill="mean").map(nside)
    expected = (2.0 * (m.size - 4) + 4.0) / (m.size - 3)
    assert mean[7] == pytest.approx(expected) and mean[1] == 2.0
    with pytest.raises(ValueError, match="fill"):
        read_fits_sky(path, fill="median")


def test_fits_invalid_nside(tmp_path):
    path = tmp_path / "bad_npix.fits"
    hdu = fits.BinTableHDU.from_columns([fits.Column(name="T", format="D", array=np.ones(1000))])
    hdu.header["PIXTYPE"] = "HEALPIX"
    hdu.header["ORDERING"] = "RING"
    hdu.header["COORDSYS"] = "G"
    fits.HDUList([fits.PrimaryHDU(), hdu]).writeto(path)
    with pytest.raises(ValueError, match=r"bad_npix\.fits.*12\*nside\*\*2"):
        read_fits_sky(path)
    with pytest.raises(FileNotFoundError, match="nope.fits"):
        read_fits_sky(tmp_path / "nope.fits")


@pytest.mark.parametrize("unit, factor", [("K", 1.0), ("K_RJ", 1.0), ("mK", 1e-3), ("mK_RJ", 1e-3),
                                          ("uK", 1e-6), ("muK", 1e-6)])
def test_fits_units(tmp_path, unit, factor):
    m = np.arange(hp.nside2npix(4), dtype=np.float64) + 1.0
    path = tmp_path / "u.fits"
    hp.write_map(str(path), m, dtype=np.float64, coord="G", column_units=unit)
    np.testing.assert_allclose(read_fits_sky(path).map(4), m * factor, rtol=1e-15)
    assert unit_to_kelvin(unit) == factor


def test_fits_unknown_and_missing_unit(tmp_path, caplog):
    m = np.ones(hp.nside2npix(4))
    bad = tmp_path / "kcmb.fits"
    hp.write_map(str(bad), m, dtype=np.float64, coord="G", column_units="K_CMB")
    with pytest.raises(ValueError, match=r"kcmb\.fits.*'K_CMB'"):
        read_fits_sky(bad)
    none = tmp_path / "nounit.fits"
    hp.write_map(str(none), 3.0 * m, dtype=np.float64, coord="G")
    with caplog.at_level(logging.WARNING, logger="gsc_harmonic.sky.fits"):
        sky = read_fits_sky(none)
    assert np.all(sky.map(4) == 3.0)
    assert any("assuming K" in rec.getMessage() for rec in caplog.records)



@pytest.mark.parametrize("unit, factor", [
    ("K", 1.0), ("k_rj", 1.0), ("KRJ", 1.0), ("mk", 1e-3), ("MK_RJ", 1e-3), ("mKRJ", 1e-3),
    ("UK", 1e-6), ("uK_RJ", 1e-6), ("ukrj", 1e-6), ("MUK", 1e-6), ("muK_RJ", 1e-6), ("mukrj", 1e-6),
    ("\u00b5K", 1e-6), ("\u00b5K_RJ", 1e-6), ("\u03bcK", 1e-6), ("\u03bcK_RJ", 1e-6), (" u K ", 1e-6)])
def test_unit_to_kelvin_every_accepted_spelling(unit, factor):
    # the module docstring's list: K, mK, uK/muK, optionally _RJ, any case, blanks ignored; RJ factors 1, 1e-3, 1e-6
    assert unit_to_kelvin(unit) == factor


def _partial_fits(path, values, units, pixels):
    """A partial-sky table (PIXEL column first, INDXSCHM = EXPLICIT) as healpy writes it, nside 8."""
    full = np.full((len(values), hp.nside2npix(8)), hp.UNSEEN)
    full[:, pixels] = values
    hp.write_map(str(path), full if len(values) > 1 else full[0], coord="G", column_units=units,
                 dtype=np.float64, partial=True)
    return path


def test_fits_partial_sky_units_are_those_of_the_map_columns(tmp_path):
    # healpy's partial table: column 1 is PIXEL (no unit), the map's unit is TUNIT2, not TUNIT1
    pixels = np.arange(300, 310)  # indices > 127: healpy cannot write an int8 PIXEL column
    vals = np.arange(1.0, 11.0)
    path = _partial_fits(tmp_path / "part.fits", [vals], "mK", pixels)
    assert fits.getheader(path, 1)["TUNIT2"] == "mK" and "TUNIT1" not in fits.getheader(path, 1)
    # the pixel-index column is not a map field
    assert [(f.name, f.n_values, f.full_sky) for f in check_fits_sky_file(path)] == [("T", 10, False)]
    with pytest.raises(ValueError, match=r"part\.fits.*field 1: the table has 1 map field"):
        read_fits_sky(path, field=1, fill="zero")
    assert not read_fits_sky(path, pol="auto", fill="zero").polarized
    got = read_fits_sky(path, fill="zero").map(8)
    expected = np.zeros(hp.nside2npix(8))
    expected[pixels] = vals * 1e-3  # mK -> K; the pixels the table lacks are filled with 0 K
    np.testing.assert_allclose(got, expected, rtol=1e-15, atol=0)
    # T, Q, U: each field's own unit (TUNIT2..4)
    tqu = np.arange(1.0, 31.0).reshape(3, 10)
    path3 = _partial_fits(tmp_path / "part3.fits", tqu, ["mK", "uK", "K"], pixels)
    got3 = read_fits_sky(path3, pol=True, fill="zero").maps_tqu(8)[:, pixels]
    np.testing.assert_allclose(got3, tqu * np.array([[1e-3], [1e-6], [1.0]]), rtol=1e-15, atol=0)


def test_fits_header_frame_wins_over_default_coord(tmp_path, caplog):
    # COORDSYS = G in the header and a configuration default of E: the header wins, the map is read as is
    m = np.arange(hp.nside2npix(4), dtype=np.float64)
    path = tmp_path / "g.fits"
    hp.write_map(str(path), m, dtype=np.float64, coord="G", column_units="K")
    with caplog.at_level(logging.INFO, logger="gsc_harmonic.sky.fits"):
        sky = read_fits_sky(path, default_coord="E")
    assert sky.nside_native == 4
    np.testing.assert_array_equal(sky.map(4), m)  # untouched pixels: no rotation
    assert any("default frame 'E' ignored" in rec.getMessage() for rec in caplog.records)
    # without COORDSYS the default applies: an ecliptic map is rotated (a_lm-defined)
    bare = tmp_path / "bare.fits"
    hp.write_map(str(bare), m, dtype=np.float64, column_units="K")
    assert read_fits_sky(bare, default_coord="E").nside_native is None


# ---------------------------------------------------------------- random --

def test_bandlimited_sky_real_field_and_rms(rng):
    sky = bandlimited_sky(20, rng, amplitude_K=2.5e-3)
    alm = sky.alm(20)
    ell, m = hp.Alm.getlm(20)
    assert np.all(alm[m == 0].imag == 0.0)
    assert alm_rms(alm, 20) == pytest.approx(2.5e-3, rel=1e-12)
    # the map rms agrees (HEALPix quadrature of a degree-40 field at nside 64: 1e-6)
    mp = sky.map(64)
    assert np.sqrt(np.mean(mp**2)) == pytest.approx(2.5e-3, rel=1e-5)


def test_bandlimited_sky_reproducible_and_spectrum():
    a = bandlimited_sky(16, np.random.default_rng(5)).alm(16)
    b = bandlimited_sky(16, np.random.default_rng(5)).alm(16)
    c = bandlimited_sky(16, np.random.default_rng(6)).alm(16)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 0.1 * np.max(np.abs(a))  # another seed: differs at the size of the a_lm
    ell, _ = hp.Alm.getlm(16)
    only_low = bandlimited_sky(16, np.random.default_rng(5), spectrum=lambda l: (l <= 4).astype(float)).alm(16)
    assert np.all(only_low[ell > 4] == 0.0) and np.any(only_low[ell <= 4] != 0.0)
    with pytest.raises(TypeError, match="Generator"):
        bandlimited_sky(8, 5)
    with pytest.raises(ValueError, match="spectrum"):
        bandlimited_sky(8, np.random.default_rng(0), spectrum="pink")
    with pytest.raises(ValueError, match="shape"):
        bandlimited_sky(8, np.random.default_rng(0), spectrum=lambda l: np.ones(3))



# --------------------------------------------------- Sky: polarized forms --

def _teb_bandlimited(lmax: int, nside: int, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """(T, E, B a_lm up to lmax, their T, Q, U maps at nside): a band-limited polarized sky, K."""
    cl = 1e-6 / (1.0 + np.arange(lmax + 1)) ** 2
    alm = gaussian_teb_alm(np.array([cl, 0.5 * cl, 0.2 * cl, 0.3 * cl]), np.random.default_rng(seed))
    return alm, np.asarray(hp.alm2map(alm, nside, lmax=lmax, pol=True, pixwin=False))


def test_map_defined_polarized_sky_alm_teb_is_healpy_map2alm_pol():
    nside, lmax = 16, 30
    _, tqu = _teb_bandlimited(lmax, nside)
    sky = Sky(map=tqu, name="tqu")
    assert sky.polarized and sky.nside_native == nside
    for lmax_out in (20, 2 * nside, 40):
        lsrc = min(3 * nside - 1, max(lmax_out, 2 * nside))
        ref = np.asarray(hp.map2alm(tqu, lmax=lsrc, iter=3, pol=True, use_pixel_weights=False))
        got = sky.alm_teb(lmax_out)
        assert got.shape == (3, hp.Alm.getsize(lmax_out))
        for k in range(3):
            np.testing.assert_array_equal(got[k], resize_alm(ref[k], lsrc, lmax_out))
        np.testing.assert_array_equal(sky.alm(lmax_out), got[0])  # alm() is T
    np.testing.assert_array_equal(sky.maps_tqu(nside), tqu)  # native maps as they are
    np.testing.assert_array_equal(sky.map(nside), tqu[0])


def test_alm_defined_polarized_sky_synthesises_q_u_exactly():
    lmax, nside = 24, 16
    alm, tqu = _teb_bandlimited(lmax, nside)
    sky = Sky(alm=alm)
    assert sky.polarized and sky.lmax_native == lmax
    np.testing.assert_allclose(sky.maps_tqu(nside), tqu, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(sky.alm_teb(lmax), alm)
    np.testing.assert_array_equal(sky.alm_teb(lmax + 5)[:, :lmax + 1], alm[:, :lmax + 1])  # m = 0 block kept


def test_intensity_sky_has_zero_e_b_and_t_equal_to_alm(rng):
    sky = bandlimited_sky(20, rng, amplitude_K=1e-3)
    assert not sky.polarized
    teb = sky.alm_teb(16)
    assert teb.shape == (3, hp.Alm.getsize(16))
    np.testing.assert_array_equal(teb[0], sky.alm(16))
    assert np.all(teb[1] == 0.0) and np.all(teb[2] == 0.0)
    tqu = sky.maps_tqu(8)
    np.testing.assert_array_equal(tqu[0], sky.map(8))
    assert np.all(tqu[1:] == 0.0)
    # a map-defined intensity sky too
    m = slab_galactic(16, half_width_deg=10.0).map(16)
    msky = Sky(map=m)
    np.testing.assert_array_equal(msky.alm_teb(32)[0], msky.alm(32))
    assert np.all(msky.alm_teb(32)[1:] == 0.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"alm": np.zeros((2, 6), complex)}, r"shape \(n,\) or \(3, n\)"),
    ({"alm": np.zeros((3, 2, 6), complex)}, r"shape \(n,\) or \(3, n\)"),
    ({"map": np.zeros((4, 12 * 4))}, r"shape \(n,\) or \(3, n\)"),
    ({"map": np.zeros((3, 100))}, "12\\*nside\\*\\*2"),
    ({"alm": np.zeros((3, 7), complex)}, "not a healpy"),
    ({"map": np.full((3, 48), 0.0)}, None),
])
def test_sky_refuses_bad_shapes(kwargs, match):
    if match is None:  # a good (3, npix) map is accepted
        assert Sky(**kwargs).polarized
        return
    with pytest.raises(ValueError, match=match):
        Sky(**kwargs)


def test_sky_refuses_bad_values_in_q_u():
    tqu = np.zeros((3, 48))
    tqu[2, 5] = hp.UNSEEN
    with pytest.raises(ValueError, match="1 NaN/inf/UNSEEN"):
        Sky(map=tqu)
    alm = np.zeros((3, hp.Alm.getsize(4)), complex)
    alm[1, 3] = np.nan
    with pytest.raises(ValueError, match="NaN or inf"):
        Sky(alm=alm)
    with pytest.raises(ValueError, match="exactly one"):
        Sky(alm=alm, map=tqu)
