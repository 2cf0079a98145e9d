"""Sky inputs a user can get wrong: FITS files that are not HEALPix tables, holes (``sky.fill``), and
built-in skies at an nside too low for them (``sky.nside``).

Expected numbers come from the FITS layout (2880-byte blocks), the HEALPix pixel geometry
(ring i of the polar cap at z = 1 - i^2 / (3 nside^2)) and hand-computed means, not from the code.
"""
from __future__ import annotations

import os
import stat
import threading

import healpy as hp
import numpy as np
import pytest
from astropy.io import fits

from gsc_harmonic.config import (
    ConfigError,
    RunConfig,
    SkyConfig,
    apply_overrides,
    config_to_toml,
    load_config,
)
from gsc_harmonic.pipeline.paper_run import build_sky
from gsc_harmonic.sky.fits import check_fits_sky_file, read_fits_sky
from gsc_harmonic.sky.galaxy import Galaxy30Params, galaxy30, galaxy_components
from gsc_harmonic.sky.schematic import slab_ecliptic, slab_galactic, spot_ngp

NSIDE = 8
NPIX = 12 * NSIDE**2  # 768


def _write_map(path, m, **kw):
    hp.write_map(str(path), m, dtype=np.float64, coord="G", column_units="K", **kw)
    return path


# ------------------------------------------------------------------ files that are not regular --

def test_fifo_is_refused_before_it_is_opened(tmp_path):
    fifo = tmp_path / "sky.fits"
    os.mkfifo(fifo)
    result: dict = {}

    def build():
        try:
            build_sky(SkyConfig(source=str(fifo)))
        except BaseException as exc:  # noqa: BLE001 - handed to the test thread
            result["exc"] = exc

    worker = threading.Thread(target=build, daemon=True)
    worker.start()
    worker.join(timeout=20.0)  # the refusal is a stat: milliseconds; an open() would wait for a writer forever
    if worker.is_alive():
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))  # release the blocked reader
        worker.join(timeout=5.0)
        pytest.fail("build_sky opened the FIFO and blocked on it")
    exc = result.get("exc")
    assert isinstance(exc, OSError), exc
    assert "sky.fits" in str(exc) and "named pipe (FIFO)" in str(exc) and "regular file" in str(exc)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # still there, untouched


def test_directory_and_device_are_refused(tmp_path):
    folder = tmp_path / "maps.fits"
    folder.mkdir()
    with pytest.raises(IsADirectoryError, match=r"maps\.fits.*is a directory.*regular file"):
        build_sky(SkyConfig(source=str(folder)))
    if not os.path.exists("/dev/zero"):
        pytest.skip("no /dev/zero on this system")
    with pytest.raises(OSError, match=r"/dev/zero.*character device.*regular file"):
        read_fits_sky("/dev/zero")
    with pytest.raises(OSError, match=r"/dev/zero.*character device"):
        check_fits_sky_file("/dev/zero")
    with pytest.raises(FileNotFoundError, match=r"absent\.fits.*no such file"):
        build_sky(SkyConfig(source=str(tmp_path / "absent.fits")))


# ------------------------------------------------------------------ files that are not tables --

def test_image_instead_of_a_healpix_table_is_named(tmp_path):
    only_image = tmp_path / "image.fits"
    fits.PrimaryHDU(np.ones((10, 20))).writeto(only_image)  # NAXIS1 = 20 (columns), NAXIS2 = 10
    with pytest.raises(ValueError, match=r"image\.fits.*no HDU 1.*2-D image of 20 x 10 values.*binary table in HDU 1"
                                         r".*12\*nside\*\*2"):
        build_sky(SkyConfig(source=str(only_image)))
    image_in_1 = tmp_path / "image1.fits"
    fits.HDUList([fits.PrimaryHDU(), fits.ImageHDU(np.ones((10, 20)))]).writeto(image_in_1)
    with pytest.raises(ValueError, match=r"image1\.fits.*HDU 1 is a 2-D image of 20 x 10 values \(ImageHDU\), "
                                         r"not a binary table"):
        read_fits_sky(image_in_1)


def test_truncated_file_says_what_is_missing(tmp_path):
    good = _write_map(tmp_path / "good.fits", np.arange(NPIX, dtype=np.float64))
    raw = good.read_bytes()
    # FITS layout: primary header (1 block) + table header (1 block) = 5760 bytes, then 768 float64 = 6144
    # bytes, padded to 3 blocks: 14400 bytes in all
    assert len(raw) == 2 * 2880 + 3 * 2880
    cut = tmp_path / "cut.fits"
    cut.write_bytes(raw[:11400])
    with pytest.raises(ValueError, match=r"cut\.fits.*truncated.*needs 6144 bytes of data from byte 5760.*"
                                         r"ends at byte 11400"):
        build_sky(SkyConfig(source=str(cut)))
    cut_header = tmp_path / "cut_header.fits"
    cut_header.write_bytes(raw[:4000])  # inside the table's header
    with pytest.raises(ValueError, match=r"cut_header\.fits.*no HDU 1.*4000 bytes are not whole 2880-byte "
                                         r"FITS blocks: truncated\?"):
        read_fits_sky(cut_header)


def test_not_fits_text_column_and_empty_table_are_named(tmp_path):
    text = tmp_path / "notes.fits"
    text.write_text("not a FITS file\n")
    with pytest.raises(ValueError, match=r"notes\.fits.*not a readable FITS file.*binary table in HDU 1"):
        read_fits_sky(text)
    strings = tmp_path / "strings.fits"
    col = fits.Column(name="T", format="10A", array=np.array(["x"] * NPIX))
    fits.HDUList([fits.PrimaryHDU(), fits.BinTableHDU.from_columns([col])]).writeto(strings)
    with pytest.raises(ValueError, match=r"strings\.fits.*field 0 \(column 'T'\) has FITS format '10A', not numbers"):
        read_fits_sky(strings, coord="G")
    empty = tmp_path / "empty.fits"
    col = fits.Column(name="T", format="D", array=np.ones(0))
    fits.HDUList([fits.PrimaryHDU(), fits.BinTableHDU.from_columns([col])]).writeto(empty)
    with pytest.raises(ValueError, match=r"empty\.fits.*holds 0 values, not 12\*nside\*\*2"):
        read_fits_sky(empty, coord="G")
    with pytest.raises(ValueError, match=r"good\.fits.*field 1: the table has 1 map field"):
        read_fits_sky(_write_map(tmp_path / "good.fits", np.ones(NPIX)), field=1)


# ------------------------------------------------------------------------------- sky.fill --

def _holes(path):
    m = np.full(NPIX, 2.0)
    m[9] = 4.0
    m[[0, 5]] = hp.UNSEEN
    m[7] = np.nan
    return _write_map(path, m)


def test_sky_fill_reaches_the_fits_reader(tmp_path):
    path = str(_holes(tmp_path / "holes.fits"))
    with pytest.raises(ValueError, match=r"holes\.fits.*3 of 768 pixels are NaN/inf/UNSEEN.*sky\.fill = \"mean\""):
        build_sky(SkyConfig(source=path))  # default "none": refused
    zero = build_sky(SkyConfig(source=path, fill="zero")).map(NSIDE)
    assert zero[0] == zero[5] == zero[7] == 0.0 and zero[9] == 4.0 and zero[1] == 2.0  # exact: copies
    mean = build_sky(apply_overrides(RunConfig(), [f"sky.source={path!r}", 'sky.fill="Mean"']).sky).map(NSIDE)
    expected = (2.0 * (NPIX - 4) + 4.0) / (NPIX - 3)  # the 765 valid pixels: 764 at 2 K, one at 4 K
    np.testing.assert_allclose(mean[[0, 5, 7]], expected, rtol=1e-15)  # one float64 sum: rounding only
    assert mean[9] == 4.0


def test_sky_fill_applies_to_each_of_t_q_u(tmp_path):
    t, q, u = np.full(NPIX, 3.0), np.full(NPIX, 0.5), np.full(NPIX, -1.0)
    q[2], q[3] = 0.9, hp.UNSEEN
    path = tmp_path / "tqu.fits"
    hp.write_map(str(path), [t, q, u], dtype=np.float64, coord="G", column_units="K")  # Q_STOKES, U_STOKES names
    with pytest.raises(ValueError, match=r"tqu\.fits', field 1 \(Q\): 1 of 768 pixels.*sky\.fill"):
        build_sky(SkyConfig(source=str(path)))
    tqu = build_sky(SkyConfig(source=str(path), fill="mean")).maps_tqu(NSIDE)
    np.testing.assert_allclose(tqu[1, 3], (0.5 * (NPIX - 2) + 0.9) / (NPIX - 1), rtol=1e-15)  # Q's own mean
    np.testing.assert_array_equal(tqu[0], t)
    np.testing.assert_array_equal(tqu[2], u)


def test_sky_fill_is_checked_and_round_trips(tmp_path):
    with pytest.raises(ConfigError, match=r"'sky\.fill'.*'median'.*'none', 'mean', 'zero'"):
        SkyConfig(source="maps/x.fits", fill="median")
    with pytest.raises(ConfigError, match=r"'sky\.fill'.*'zero'.*built-in sky 'galaxy30'"):
        SkyConfig(fill="zero")
    with pytest.raises(ConfigError, match=r"'sky\.fill'.*expected a string"):
        SkyConfig(source="maps/x.fits", fill=None)  # type: ignore[arg-type]
    cfg = apply_overrides(RunConfig(), ['sky.source="maps/x.fits"', 'sky.fill="zero"'])
    path = tmp_path / "c.toml"
    path.write_text(config_to_toml(cfg))
    assert 'fill = "zero"' in path.read_text()
    assert load_config(path).sky.fill == "zero"
    assert SkyConfig().fill == "none"


# -------------------------------------------------------------------- built-in skies at low nside --

@pytest.mark.parametrize("source", ["galaxy30", "galaxy30_pol", "spot_ngp"])
def test_too_low_nside_of_a_builtin_sky_is_refused_in_one_line(source):
    with pytest.raises(ConfigError) as exc:
        apply_overrides(RunConfig(), [f"sky.source={source!r}", "sky.nside=8"])
    msg = str(exc.value)
    assert "'sky.nside'" in msg and " 8 " in msg and f"{source!r} needs nside >= 16" in msg and "\n" not in msg
    assert SkyConfig(source=source, nside=16).nside == 16  # the boundary is accepted


def test_slabs_and_cmb_are_valid_from_nside_1():
    # HEALPix nside 1: rings at z = 2/3, 0, -2/3 of 4 pixels each; only the equator (b = 0) is in |b| <= 5 deg
    slab = build_sky(SkyConfig(source="slab_galactic", nside=1)).map(1)
    np.testing.assert_array_equal(slab, [0.0] * 4 + [1.0] * 4 + [0.0] * 4)
    cmb = build_sky(SkyConfig(source="cmb_pol", nside=1))
    assert cmb.lmax_native == 2 and np.all(np.isfinite(cmb.alm_teb(2)))
    assert build_sky(SkyConfig(source="slab_ecliptic", nside=1)).map(1).max() == 1.0


def test_galaxy_below_zero_is_refused_naming_nside_and_seed():
    with pytest.raises(ValueError, match=r"galaxy30: nside 8, seed 1234: .* dips to -.* K .*below 0 K"):
        galaxy30(nside=8)
    # nside 16: most seeds are positive; seed 12 rings to -6.4e-6 K near the south pole (galaxy module docstring)
    with pytest.raises(ValueError, match=r"nside 16, seed 12: .*dips to -6\.4\de-06 K.*another seed or nside >= 32"):
        galaxy30(nside=16, seed=12)
    ok = galaxy30(nside=16, seed=1234)
    # an antenna temperature: positive everywhere on a grid 5x finer than the band limit's wavelength
    assert ok.map(256).min() > 0.0


def test_galaxy_random_field_is_empty_not_nan_below_its_band():
    # lmax = 5 < random_lmin = 8: no multipole of the random field, so no structure (and no 0/0)
    p = Galaxy30Params()
    a, b = galaxy_components(4, 5, 1, p), galaxy_components(4, 5, 2, p)
    for name in a:
        assert np.all(np.isfinite(a[name])), name
        np.testing.assert_array_equal(a[name], b[name])  # nothing random left: the seed does not matter


def test_spot_without_pixels_is_refused():
    # polar-cap ring i at z = 1 - i^2 / (3 nside^2): nside 8 ring 1 at 5.85 deg (outside 5 deg), nside 16
    # ring 1 at 2.92 deg (4 pixels inside), ring 2 at 5.85 deg (outside)
    assert np.degrees(np.arccos(1.0 - 1.0 / (3 * 8**2))) > 5.0
    with pytest.raises(ValueError, match=r"spot_ngp: no pixel centre at nside 8 .*radius_deg = 5 deg.*0 K"):
        spot_ngp(8)
    assert np.count_nonzero(spot_ngp(16).map(16)) == 4
    # the ecliptic slab at nside 1: the 12 pixel centres' ecliptic latitudes are all above 1 deg
    vec = hp.Rotator(coord=["G", "E"])(np.asarray(hp.pix2vec(1, np.arange(12))))
    assert np.degrees(np.min(np.abs(np.arcsin(vec[2])))) > 1.0
    with pytest.raises(ValueError, match=r"slab_ecliptic: no pixel centre at nside 1 .*half_width_deg = 1 deg"):
        slab_ecliptic(1, half_width_deg=1.0)


def test_narrow_slab_keeps_its_equator_ring():
    # a 0.5-degree galactic slab still holds nside 1's equator ring (b = 0 exactly), edge or not
    assert np.count_nonzero(slab_galactic(1, half_width_deg=0.5).map(1)) == 4
    assert np.count_nonzero(slab_galactic(1, half_width_deg=0.5, edge_deg=0.5).map(1)) == 4
