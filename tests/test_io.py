"""On-disk products: the HDF5 layout of docs/file_formats.md, FITS maps, JSON, atomic writes."""
from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import healpy as hp
import numpy as np
import pytest
from astropy.io import fits as afits

import gsc_harmonic
from gsc_harmonic.config import RunConfig, config_to_toml
from gsc_harmonic.io.atomic import atomic_path, read_json, write_json, write_text
from gsc_harmonic.io.maps_fits import (
    fits_has_qu_columns,
    read_iqu_maps_fits,
    read_maps_fits,
    write_iqu_maps_fits,
    write_maps_fits,
)
from gsc_harmonic.io.run_dir import prepare_output_dir
from gsc_harmonic.io.tod_h5 import read_tod_h5, write_detector_tod_h5, write_tod_h5

REGIONS = ("main", "intermediate", "far")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20010101)


@pytest.fixture
def tod(rng):
    n_s, n_p, nside = 6, 5, 8
    theta = rng.uniform(0.0, np.pi, (n_s, n_p))
    phi = rng.uniform(0.0, 2 * np.pi, (n_s, n_p))
    psi = rng.uniform(-np.pi, np.pi, (n_s, n_p))
    pixel = hp.ang2pix(nside, theta, phi)
    signals = {r: rng.normal(0.0, 1e-5, (n_s, n_p)) for r in REGIONS}
    attrs = {"nside": nside, "engine": "harmonic", "config": config_to_toml(RunConfig())}
    return dict(theta=theta, phi=phi, psi=psi, pixel=pixel, signals=signals, attrs=attrs)


def no_temporaries(directory: Path) -> bool:
    return not [p for p in directory.iterdir() if ".tmp-" in p.name]


# ------------------------------------------------------------------ HDF5
def test_tod_h5_schema(tmp_path, tod):
    path = write_tod_h5(tmp_path / "tod.h5", **tod)
    shape = tod["theta"].shape
    with h5py.File(path, "r") as f:
        assert set(f) == {"pointing", "signal"}
        assert set(f["pointing"]) == {"theta", "phi", "psi", "pixel"}
        for k in ("theta", "phi", "psi"):
            d = f["pointing"][k]
            assert d.dtype == np.float64 and d.shape == shape
            np.testing.assert_array_equal(d[()], tod[k])
        assert f["pointing/pixel"].dtype == np.int64 and f["pointing/pixel"].shape == shape
        np.testing.assert_array_equal(f["pointing/pixel"][()], tod["pixel"])
        assert list(f["signal"]) == list(REGIONS)  # creation order kept
        for r in REGIONS:
            d = f[f"signal/{r}"]
            assert d.dtype == np.float64 and d.shape == shape
            np.testing.assert_array_equal(d[()], tod["signals"][r])
        attrs = dict(f.attrs)
        for key in ("units", "coord", "nside", "engine", "package_version", "config"):
            assert key in attrs
        assert attrs["units"] == "K" and attrs["coord"] == "G"
        assert int(attrs["nside"]) == 8 and attrs["engine"] == "harmonic"
        assert attrs["package_version"] == gsc_harmonic.__version__
        assert attrs["config"] == tod["attrs"]["config"]
    assert no_temporaries(tmp_path)


def test_tod_h5_read_back_and_extra_attrs(tmp_path, tod):
    tod["attrs"].update(epsilon=1e-5, regions=list(REGIONS), edges_deg=[1.2, 5.0],
                        timings={"main": 1.5}, ok=True)
    data = read_tod_h5(write_tod_h5(tmp_path / "tod.h5", **tod))
    for k in ("theta", "phi", "psi", "pixel"):
        np.testing.assert_array_equal(data[k], tod[k])
    assert data["pixel"].dtype == np.int64
    assert list(data["signals"]) == list(REGIONS)
    a = data["attrs"]
    assert a["nside"] == 8 and isinstance(a["nside"], int)
    assert a["epsilon"] == 1e-5 and a["ok"] is True
    assert list(a["regions"]) == list(REGIONS)
    np.testing.assert_array_equal(a["edges_deg"], [1.2, 5.0])
    assert json.loads(a["timings"]) == {"main": 1.5}


def test_tod_h5_validation(tmp_path, tod):
    bad = dict(tod, psi=tod["psi"][:, :-1])
    with pytest.raises(ValueError, match="pointing/psi"):
        write_tod_h5(tmp_path / "a.h5", **bad)
    with pytest.raises(ValueError, match="pointing/pixel must be integer"):
        write_tod_h5(tmp_path / "a.h5", **dict(tod, pixel=tod["pixel"].astype(float)))
    with pytest.raises(ValueError, match="signal/far"):
        write_tod_h5(tmp_path / "a.h5",
                     **dict(tod, signals={**tod["signals"], "far": np.zeros(3)}))
    with pytest.raises(ValueError, match="missing required attribute.*config"):
        write_tod_h5(tmp_path / "a.h5", **dict(tod, attrs={"nside": 8, "engine": "direct"}))
    with pytest.raises(ValueError, match="shape \\(n_s, n_p\\)"):
        write_tod_h5(tmp_path / "a.h5", **{k: (v.ravel() if isinstance(v, np.ndarray) else v)
                                          for k, v in tod.items()})
    assert not (tmp_path / "a.h5").exists() and no_temporaries(tmp_path)


def _detector_tod(tod, names=("a", "b")):
    """Several detectors at one beam centre, psi turned by 0.5 rad per detector."""
    pointing = {d: {"theta": tod["theta"], "phi": tod["phi"], "psi": tod["psi"] + 0.5 * i, "pixel": tod["pixel"]}
                for i, d in enumerate(names)}
    signals = {d: {r: v * (i + 1) for r, v in tod["signals"].items()} for i, d in enumerate(names)}
    return pointing, signals


def test_detector_tod_h5_schema_and_read_back(tmp_path, tod):
    pointing, signals = _detector_tod(tod)
    path = write_detector_tod_h5(tmp_path / "tod.h5", pointing=pointing, signals=signals, attrs=tod["attrs"],
                                 detector_attrs={"b": {"psi_pol": 0.5, "units": "K"}})
    with h5py.File(path, "r") as f:
        assert set(f) == {"pointing", "signal"} and list(f["signal"]) == ["a", "b"]
        assert list(f.attrs["detectors"]) == ["a", "b"]
        for d in ("a", "b"):
            assert set(f[f"pointing/{d}"]) == {"theta", "phi", "psi", "pixel"}
            assert list(f[f"signal/{d}"]) == list(REGIONS)
            assert f[f"pointing/{d}/psi"].dtype == np.float64 and f[f"pointing/{d}/pixel"].dtype == np.int64
            assert f[f"pointing/{d}/theta"].attrs["units"] == "rad" and f[f"signal/{d}/far"].attrs["units"] == "K"
        np.testing.assert_array_equal(f["pointing/b/psi"][()], tod["psi"] + 0.5)
        assert f["signal/b"].attrs["psi_pol"] == 0.5
    data = read_tod_h5(path)
    assert data["detectors"] == ["a", "b"] and data["detector_attrs"]["b"]["psi_pol"] == 0.5
    for d in ("a", "b"):
        for k in ("theta", "phi", "psi", "pixel"):
            np.testing.assert_array_equal(data["pointing"][d][k], pointing[d][k])
        for r in REGIONS:
            np.testing.assert_array_equal(data["signals"][d][r], signals[d][r])
    assert data["attrs"]["config"] == tod["attrs"]["config"] and no_temporaries(tmp_path)


def test_detector_tod_h5_validation(tmp_path, tod):
    pointing, signals = _detector_tod(tod)
    with pytest.raises(ValueError, match="same detectors"):
        write_detector_tod_h5(tmp_path / "a.h5", pointing=pointing, signals={"a": signals["a"]}, attrs=tod["attrs"])
    bad = {**pointing, "b": {**pointing["b"], "psi": tod["psi"][:, :-1]}}
    with pytest.raises(ValueError, match="pointing/b/psi"):
        write_detector_tod_h5(tmp_path / "a.h5", pointing=bad, signals=signals, attrs=tod["attrs"])
    with pytest.raises(ValueError, match="regions differ"):
        write_detector_tod_h5(tmp_path / "a.h5", pointing=pointing,
                              signals={"a": signals["a"], "b": {"main": signals["b"]["main"]}}, attrs=tod["attrs"])
    assert not (tmp_path / "a.h5").exists() and no_temporaries(tmp_path)


# ------------------------------------------------------------------ FITS
def test_iqu_maps_fits_readable_with_healpy(tmp_path, rng):
    nside = 4
    npix = hp.nside2npix(nside)
    iqu = {r: rng.normal(size=(3, npix)) for r in REGIONS}
    iqu["far"][:, :7] = hp.UNSEEN
    hits = rng.integers(0, 10, npix)
    path = write_iqu_maps_fits(tmp_path / "maps.fits", iqu, hits, nside=nside, rcond_threshold=1e-3,
                               extra_header=[("ENGINE", "harmonic", "engine used")])
    np.testing.assert_array_equal(hp.read_map(path, field=(0, 1, 2), dtype=None), iqu["main"])  # I, Q, U
    np.testing.assert_array_equal(hp.read_map(path, field=9, dtype=None), hits)
    back, back_hits, header = read_iqu_maps_fits(path)
    assert list(back) == list(REGIONS)
    for r in REGIONS:
        np.testing.assert_array_equal(back[r], iqu[r])
    np.testing.assert_array_equal(back_hits, hits)
    assert header["RCONDMIN"] == 1e-3 and header["POLCCONV"] == "COSMO" and header["ENGINE"] == "harmonic"
    assert [header[f"TTYPE{i + 1}"] for i in range(10)] == [f"{r}_{s}" for r in REGIONS for s in "IQU"] + ["hits"]
    with pytest.raises(ValueError, match="shape \\(3, npix\\)"):
        write_iqu_maps_fits(tmp_path / "b.fits", {"main": np.zeros(npix)}, hits, nside=nside, rcond_threshold=1e-3)
    intensity = write_maps_fits(tmp_path / "i.fits", {"main": np.zeros(npix)}, hits, nside=nside)
    with pytest.raises(ValueError, match="not an I, Q, U maps file"):
        read_iqu_maps_fits(intensity)


def test_maps_fits_readable_with_healpy(tmp_path, rng):
    nside = 4
    npix = hp.nside2npix(nside)
    maps = {r: rng.normal(size=npix) for r in REGIONS}
    maps["far"][:5] = hp.UNSEEN
    hits = rng.integers(0, 10, npix)
    path = write_maps_fits(tmp_path / "maps.fits", maps, hits, nside=nside,
                           extra_header=[("ENGINE", "harmonic", "engine used")])
    for i, r in enumerate(REGIONS):
        m = hp.read_map(path, field=i, dtype=None)
        np.testing.assert_array_equal(m, maps[r])
    h, header = hp.read_map(path, field=3, dtype=None, h=True)
    np.testing.assert_array_equal(h, hits)
    header = dict(header)
    assert header["COORDSYS"] == "G" and header["ORDERING"] == "RING"
    assert header["NSIDE"] == nside and header["ENGINE"] == "harmonic"
    assert [header[f"TTYPE{i + 1}"].lower() for i in range(4)] == [*REGIONS, "hits"]
    assert [header.get(f"TUNIT{i + 1}") for i in range(3)] == ["K"] * 3

    back, back_hits, hdr = read_maps_fits(path)
    assert [k.lower() for k in back] == list(REGIONS)
    for r, m in zip(REGIONS, back.values()):
        np.testing.assert_array_equal(m, maps[r])
    assert back_hits.dtype == np.int64
    np.testing.assert_array_equal(back_hits, hits)
    assert no_temporaries(tmp_path)


def test_maps_fits_validation(tmp_path):
    with pytest.raises(ValueError, match="expected \\(192,\\)"):
        write_maps_fits(tmp_path / "m.fits", {"main": np.zeros(10)}, np.zeros(192, int),
                        nside=4)
    with pytest.raises(ValueError, match="hits must be an integer"):
        write_maps_fits(tmp_path / "m.fits", {"main": np.zeros(192)}, np.zeros(192),
                        nside=4)
    assert not (tmp_path / "m.fits").exists()


# ------------------------------------------------------------------ JSON
def test_json_numpy_and_non_finite(tmp_path):
    obj = {"main": {"max": np.float64(1.5e-5), "n": np.int64(3), "rms": np.float32(2.0),
                    "arr": np.arange(3), "nan": float("nan")},
           "path": Path("/x/y"), "regions": ("main", "far"), "flag": np.bool_(True)}
    path = write_json(tmp_path / "summary.json", obj)
    text = path.read_text()
    assert "NaN" not in text and text.endswith("\n")
    back = read_json(path)
    assert back == {"main": {"max": 1.5e-5, "n": 3, "rms": 2.0, "arr": [0, 1, 2],
                             "nan": None},
                    "path": "/x/y", "regions": ["main", "far"], "flag": True}
    with pytest.raises(TypeError, match="cannot write"):
        write_json(tmp_path / "bad.json", {"x": object()})
    assert not (tmp_path / "bad.json").exists() and no_temporaries(tmp_path)


# ------------------------------------------------------------------ atomic writes
def test_atomic_path_success_replaces(tmp_path):
    final = tmp_path / "out.txt"
    final.write_text("old")
    with atomic_path(final) as tmp:
        assert tmp.parent == tmp_path
        assert tmp.name == f".out.txt.tmp-{os.getpid()}"
        tmp.write_text("new")
        assert final.read_text() == "old"  # not visible before the end
    assert final.read_text() == "new"
    assert no_temporaries(tmp_path)


@pytest.mark.parametrize("exc_type", [RuntimeError, KeyboardInterrupt])
def test_atomic_path_exception_leaves_nothing(tmp_path, exc_type):
    final = tmp_path / "new.h5"
    with pytest.raises(exc_type):
        with atomic_path(final) as tmp:
            tmp.write_bytes(b"partial")
            raise exc_type("boom")
    assert not final.exists()
    assert no_temporaries(tmp_path)


def test_atomic_path_exception_keeps_existing_file(tmp_path, tod):
    final = tmp_path / "tod.h5"
    write_tod_h5(final, **tod)
    before = final.read_bytes()
    with pytest.raises(RuntimeError):
        with atomic_path(final) as tmp:
            tmp.write_bytes(b"garbage")
            raise RuntimeError("fail mid-write")
    assert final.read_bytes() == before
    assert no_temporaries(tmp_path)


def test_atomic_path_nothing_written(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing was written"):
        with atomic_path(tmp_path / "x.txt"):
            pass
    assert not (tmp_path / "x.txt").exists()


def test_sigkill_mid_write_leaves_no_final_file(tmp_path):
    final = tmp_path / "tod.h5"
    script = textwrap.dedent(f"""
        import sys, time
        from gsc_harmonic.io.atomic import atomic_path
        with atomic_path({str(final)!r}) as tmp:
            with open(tmp, "wb") as f:
                f.write(b"x" * 4096)
                f.flush()
                print("writing", flush=True)
                time.sleep(60)
    """)
    with subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                          stderr=subprocess.DEVNULL, text=True) as proc:
        try:
            assert proc.stdout.readline().strip() == "writing"
            assert list(tmp_path.glob(".tod.h5.tmp-*"))  # the write really is in progress
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=10)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not final.exists()


def test_write_text(tmp_path):
    p = write_text(tmp_path / "config.toml", "a = 1\n")
    assert p.read_text() == "a = 1\n" and no_temporaries(tmp_path)


# ------------------------------------------------------------------ output directory
def test_prepare_output_dir(tmp_path):
    new = prepare_output_dir(tmp_path / "a" / "b", overwrite=False)
    assert new.is_dir()
    assert prepare_output_dir(new, overwrite=False) == new  # empty: fine
    (new / "tod.h5").write_bytes(b"x")
    with pytest.raises(FileExistsError, match=str(new)):
        prepare_output_dir(new, overwrite=False)
    assert (new / "tod.h5").read_bytes() == b"x"  # refused, nothing touched
    assert prepare_output_dir(new, overwrite=True) == new
    assert (new / "tod.h5").exists()  # overwrite does not delete up front
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(FileExistsError, match="not a directory"):
        prepare_output_dir(f, overwrite=True)


# ------------------------------------------------------------------ mutation audit: atomic writes
def test_atomic_path_fsyncs_the_temporary_file_before_the_rename(tmp_path, monkeypatch):
    # the order is the guarantee: data on disk first, then the name (a crash after a rename of an
    # unflushed file can leave a complete-looking name over missing data)
    events = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(os, "fsync", lambda fd: (events.append(("fsync", os.readlink(f"/proc/self/fd/{fd}"))),
                                                 real_fsync(fd)))
    monkeypatch.setattr(os, "replace", lambda a, b: (events.append(("replace", str(a), str(b))),
                                                     real_replace(a, b)))
    final = tmp_path / "summary.json"
    write_text(final, "{}\n")
    tmp = str(tmp_path / f".summary.json.tmp-{os.getpid()}")
    assert events == [("fsync", tmp), ("replace", tmp, str(final))]


def test_atomic_path_never_renames_a_stale_temporary_file(tmp_path):
    # a temporary file left by a killed process that had our pid is removed first: a body that
    # writes nothing must not publish it under the final name
    final = tmp_path / "tod.h5"
    (tmp_path / f".tod.h5.tmp-{os.getpid()}").write_bytes(b"half a file")
    with pytest.raises(FileNotFoundError, match="nothing was written"):
        with atomic_path(final):
            pass
    assert not final.exists() and no_temporaries(tmp_path)


def test_write_text_is_utf8(tmp_path):
    # config.toml may carry non-ASCII text (a path, a comment); TOML files are UTF-8 by definition
    text = 'directory = "/données/Ω"\n'
    p = write_text(tmp_path / "config.toml", text)
    assert p.read_bytes() == text.encode("utf-8")


def test_os_error_naming_keeps_another_file_and_drops_the_temporary(tmp_path):
    from gsc_harmonic.io.atomic import os_error_naming
    final, tmp = tmp_path / "maps.fits", tmp_path / ".maps.fits.tmp-1"
    other = tmp_path / "sky.fits"
    e = os_error_naming(OSError(errno.EACCES, "Permission denied", str(other)), final, tmp)
    assert isinstance(e, PermissionError) and str(final) in str(e) and str(other) in str(e)
    e = os_error_naming(OSError(errno.ENOSPC, "No space left on device", str(tmp)), final, tmp)
    assert str(e) == f"[Errno {errno.ENOSPC}] cannot write {final}: No space left on device"  # tmp not named
    named = OSError(errno.ENOSPC, f"cannot write {final}")
    assert os_error_naming(named, final, tmp) is named  # already names it: unchanged


# ------------------------------------------------------------------ mutation audit: tod.h5 attributes
def test_tod_h5_group_and_pixel_attributes(tmp_path, tod):
    # docs/file_formats.md, tod.h5: pointing groups units = "rad" and coord; pixel ordering RING and nside;
    # signal groups and datasets units (the root's, here a caller's "mK" that must win over the default "K")
    tod["attrs"].update(units="mK", coord="E")
    path = write_tod_h5(tmp_path / "tod.h5", **tod)
    with h5py.File(path, "r") as f:
        assert f.attrs["units"] == "mK" and f.attrs["coord"] == "E"
        assert f["pointing"].attrs["units"] == "rad" and f["pointing"].attrs["coord"] == "E"
        assert f["pointing/pixel"].attrs["ordering"] == "RING" and f["pointing/pixel"].attrs["nside"] == 8
        assert f["signal"].attrs["units"] == "mK" and f["signal/far"].attrs["units"] == "mK"
    pointing, signals = _detector_tod(tod)
    path = write_detector_tod_h5(tmp_path / "tod2.h5", pointing=pointing, signals=signals, attrs=tod["attrs"])
    with h5py.File(path, "r") as f:
        for g in ("pointing", "pointing/a", "pointing/b"):
            assert f[g].attrs["units"] == "rad" and f[g].attrs["coord"] == "E", g
        assert f["pointing/b/pixel"].attrs["ordering"] == "RING" and f["pointing/b/pixel"].attrs["nside"] == 8
        assert f["signal"].attrs["units"] == "mK" and f["signal/b"].attrs["units"] == "mK"


def test_tod_h5_refuses_bad_names_and_detector_orders(tmp_path, tod):
    for bad in ("a/b", ".hidden", ""):
        with pytest.raises(ValueError, match="cannot be an HDF5 dataset name"):
            write_tod_h5(tmp_path / "a.h5", **dict(tod, signals={bad: tod["signals"]["main"]}))
    pointing, signals = _detector_tod(tod)
    with pytest.raises(ValueError, match="same detectors, in order"):  # the same names, another order
        write_detector_tod_h5(tmp_path / "a.h5", pointing=pointing, signals={"b": signals["b"], "a": signals["a"]},
                              attrs=tod["attrs"])
    with pytest.raises(ValueError, match="cannot be an HDF5 group name"):
        write_detector_tod_h5(tmp_path / "a.h5", pointing={"x/y": pointing["a"]}, signals={"x/y": signals["a"]},
                              attrs=tod["attrs"])
    assert not (tmp_path / "a.h5").exists() and no_temporaries(tmp_path)


# ------------------------------------------------------------------ mutation audit: maps.fits
def test_maps_fits_refuses_bad_nside_coord_and_a_hits_region(tmp_path):
    npix = hp.nside2npix(3)  # 108: a valid ring count, not a power of two
    with pytest.raises(ValueError, match="power of 2"):
        write_maps_fits(tmp_path / "m.fits", {"main": np.zeros(npix)}, np.zeros(npix, int), nside=3)
    with pytest.raises(ValueError, match="coord must be"):
        write_maps_fits(tmp_path / "m.fits", {"main": np.zeros(192)}, np.zeros(192, int), nside=4, coord="Q")
    with pytest.raises(ValueError, match="reserved for the hit count"):
        write_maps_fits(tmp_path / "m.fits", {"main": np.zeros(192), "hits": np.zeros(192)}, np.zeros(192, int),
                        nside=4)
    assert not (tmp_path / "m.fits").exists() and no_temporaries(tmp_path)


def test_maps_fits_column_formats_and_gzip(tmp_path, rng):
    # read with astropy, not healpy: the stored formats are float64 ('D') for maps and int64 ('K') for hits,
    # and a ".fits.gz" path holds a gzip stream (magic bytes 1f 8b)
    hits = rng.integers(0, 2**40, 192)  # beyond float32 and int32
    for name in ("maps.fits", "maps.fits.gz"):
        path = write_maps_fits(tmp_path / name, {"main": rng.normal(size=192)}, hits, nside=4, coord="E")
        with afits.open(path) as hdul:
            cols = hdul[1].columns
            assert [c.format for c in cols] == ["D", "K"] and cols.names == ["main", "hits"]
            np.testing.assert_array_equal(hdul[1].data["hits"].ravel(), hits)
            assert hdul[1].header["COORDSYS"] == "E"
        assert (path.read_bytes()[:2] == b"\x1f\x8b") == name.endswith(".gz")
    assert no_temporaries(tmp_path)


def test_iqu_maps_fits_header_threshold_and_extra_columns(tmp_path, rng):
    # RCONDMIN is the threshold given (here not the default 1e-3); POLAR = T, POLCCONV = COSMO
    iqu = {"main": rng.normal(size=(3, 192))}
    path = write_iqu_maps_fits(tmp_path / "m.fits", iqu, np.ones(192, int), nside=4, rcond_threshold=0.02)
    with afits.open(path) as hdul:
        h = hdul[1].header
        assert h["RCONDMIN"] == 0.02 and h["POLAR"] is True and h["POLCCONV"] == "COSMO"
    # a table with I, Q, U columns and one more map is not an I, Q, U maps file
    cols = {"main_I": iqu["main"][0], "main_Q": iqu["main"][1], "main_U": iqu["main"][2], "other": iqu["main"][0]}
    extra = write_maps_fits(tmp_path / "x.fits", cols, np.ones(192, int), nside=4)
    with pytest.raises(ValueError, match="not an I, Q, U maps file"):
        read_iqu_maps_fits(extra)


@pytest.mark.parametrize("names, expected", [
    (["I_STOKES", "Q_STOKES", "U_STOKES"], True),
    (["TEMPERATURE", "Q_POLARISATION", "U_POLARISATION"], True),
    (["main_I", "main_Q", "main_U", "hits"], True),
    (["main", "intermediate", "far", "hits"], False),
    (["I_STOKES", "HITS", "II_COV"], False),
    (["I_STOKES", "Q2", "U2"], False),  # a digit is part of the word: Q2 is not Q
])
def test_fits_has_qu_columns(tmp_path, names, expected):
    cols = [afits.Column(name=n, format="D", array=np.zeros(12)) for n in names]
    path = tmp_path / "t.fits"
    afits.HDUList([afits.PrimaryHDU(), afits.BinTableHDU.from_columns(cols)]).writeto(path)
    assert fits_has_qu_columns(path) is expected


def test_fits_has_qu_columns_skips_the_pixel_column_of_a_partial_sky(tmp_path):
    path = tmp_path / "partial.fits"
    hp.write_map(path, [np.ones(192)] * 3, partial=True, column_names=["I_STOKES", "Q_STOKES", "U_STOKES"])
    with afits.open(path) as hdul:
        assert hdul[1].columns.names[0] == "PIXEL"  # healpy's explicit index column comes first
    assert fits_has_qu_columns(path) is True
