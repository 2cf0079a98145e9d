"""End-to-end runs through the CLI: the output files (docs/file_formats.md), atomic writes
under Ctrl-C, harmonic vs direct through the pipeline (1e-3 of each region's peak), and a run with a
user's own GRASP files and an ecliptic FITS sky.

Every run is tiny (``cli_runs.SMALL_SETTINGS``); outputs are read with plain h5py /
healpy / json, never with the package's own readers.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import h5py
import healpy as hp
import numpy as np
import pytest

import gsc_harmonic
from gsc_harmonic.config import load_config

from cli_runs import (
    N_SAMPLES,
    N_SPIN,
    OUT_NSIDE,
    REGIONS,
    assert_complete_product,
    child_env,
    expected_config,
    run_main,
    script,
    set_args,
    shared_run,
    temporaries,
)

SHAPE = (N_SPIN, N_SAMPLES)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    return shared_run(tmp_path_factory)


@pytest.fixture(scope="module")
def tod(run_dir) -> dict:
    """tod.h5 of the shared run, read with plain h5py."""
    with h5py.File(run_dir / "tod.h5", "r") as f:
        out = {"groups": set(f), "attrs": dict(f.attrs)}
        out["pointing_keys"] = set(f["pointing"])
        out["signal_keys"] = list(f["signal"])
        for k in ("theta", "phi", "psi", "pixel"):
            out[k] = f["pointing"][k][()]
        out["signal"] = {k: f["signal"][k][()] for k in f["signal"]}
    return out


# ------------------------------------------------------------------ tod.h5
def test_tod_datasets_shapes_and_dtypes(tod):
    assert tod["groups"] == {"pointing", "signal"}
    assert tod["pointing_keys"] == {"theta", "phi", "psi", "pixel"}
    assert tod["signal_keys"] == list(REGIONS)
    for k in ("theta", "phi", "psi"):
        assert tod[k].dtype == np.float64 and tod[k].shape == SHAPE, k
        assert np.all(np.isfinite(tod[k]))
    assert tod["pixel"].dtype == np.int64 and tod["pixel"].shape == SHAPE
    for name, g in tod["signal"].items():
        assert g.dtype == np.float64 and g.shape == SHAPE, name
        assert np.all(np.isfinite(g)) and np.any(g != 0.0), name
    # radians: theta in [0, pi], phi in [0, 2 pi)
    assert np.all((tod["theta"] >= 0.0) & (tod["theta"] <= np.pi))
    assert np.all((tod["phi"] >= 0.0) & (tod["phi"] < 2.0 * np.pi))
    assert np.ptp(tod["phi"]) > np.pi  # not degrees squeezed into [0, 2 pi), not all on one side
    assert np.all(np.abs(tod["psi"]) <= 4.0 * np.pi)


def test_tod_pixel_is_ring_pixel_of_beam_centre(tod):
    nside = int(tod["attrs"]["nside"])
    assert nside == OUT_NSIDE
    expect = hp.ang2pix(nside, tod["theta"], tod["phi"], nest=False)
    np.testing.assert_array_equal(tod["pixel"], expect)
    assert not np.array_equal(tod["pixel"], hp.ang2pix(nside, tod["theta"], tod["phi"], nest=True))


def test_tod_attributes(tod, run_dir, tmp_path):
    a = tod["attrs"]
    assert {"units", "coord", "nside", "engine", "package_version", "config"} <= set(a)
    assert a["units"] == "K" and a["coord"] == "G" and a["engine"] == "harmonic"
    assert a["package_version"] == gsc_harmonic.__version__
    cfg_file = tmp_path / "from_attr.toml"
    cfg_file.write_text(a["config"], encoding="utf-8")
    cfg = load_config(cfg_file)
    assert cfg == expected_config()
    assert cfg == load_config(run_dir / "config.toml")


def test_pointing_is_the_beam_centre_of_spec_geometry(tod):
    """theta, phi are the galactic beam centre of docs/conventions.md #2-#5, computed here from scratch."""
    cfg = expected_config().scan
    alpha, tb, pb = np.radians([cfg.alpha_deg, cfg.theta_b_deg, cfg.phi_b_deg])
    lam = np.radians(cfg.lambda0_deg) + 2 * np.pi * np.arange(N_SPIN) / N_SPIN
    om = 2 * np.pi * np.arange(N_SAMPLES) / N_SAMPLES
    s = np.stack([np.cos(lam), np.sin(lam), np.zeros_like(lam)], -1)[:, None, :]
    z = np.array([0.0, 0.0, 1.0])
    zxs = np.cross(z, s)
    p = np.cos(alpha) * s + np.sin(alpha) * (np.cos(om)[None, :, None] * z + np.sin(om)[None, :, None] * zxs)
    xt = s - np.sum(s * p, -1, keepdims=True) * p
    xt /= np.linalg.norm(xt, axis=-1, keepdims=True)
    yt = np.cross(p, xt)
    b_ecl = np.sin(tb) * np.cos(pb) * xt + np.sin(tb) * np.sin(pb) * yt + np.cos(tb) * p
    b_gal = np.asarray(hp.Rotator(coord=["E", "G"])(b_ecl.reshape(-1, 3).T)).T.reshape(b_ecl.shape)
    got = hp.ang2vec(tod["theta"].ravel(), tod["phi"].ravel()).reshape(b_gal.shape)
    sep = np.linalg.norm(got - b_gal, axis=-1)  # chord = angle (radians) for small angles
    assert np.max(sep) < 1e-10


# ------------------------------------------------------------------ maps.fits
def test_maps_fits_is_the_coadded_mean(tod, run_dir):
    path = run_dir / "maps.fits"
    header = dict(hp.read_map(path, field=0, h=True)[1])
    assert header["COORDSYS"].upper().startswith("G")
    assert header["ORDERING"] == "RING" and int(header["NSIDE"]) == OUT_NSIDE
    names = [header[f"TTYPE{i + 1}"].lower() for i in range(len(REGIONS) + 1)]
    assert names == [*REGIONS, "hits"]
    npix = hp.nside2npix(OUT_NSIDE)
    pix = tod["pixel"].ravel()
    hits_expect = np.bincount(pix, minlength=npix)
    hits = hp.read_map(path, field=len(REGIONS), dtype=None)
    np.testing.assert_array_equal(hits, hits_expect)
    assert hits.max() >= 2, "test needs pixels with several samples to test the mean"
    seen = hits_expect > 0
    for i, name in enumerate(REGIONS):
        m = hp.read_map(path, field=i, dtype=np.float64)
        sums = np.bincount(pix, weights=tod["signal"][name].ravel(), minlength=npix)
        np.testing.assert_allclose(m[seen], sums[seen] / hits_expect[seen], rtol=1e-12, atol=0)
        assert np.all(m[~seen] == hp.UNSEEN), name


# ------------------------------------------------------------------ summary.json
def test_summary_json(tod, run_dir):
    s = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    assert s["engine"] == "harmonic" and s["nside"] == OUT_NSIDE
    assert set(s["regions"]) == set(REGIONS)
    path = run_dir / "maps.fits"
    _, lat = hp.pix2ang(OUT_NSIDE, np.arange(hp.nside2npix(OUT_NSIDE)), lonlat=True)
    fractions = {}
    for i, name in enumerate(REGIONS):
        r = s["regions"][name]
        g = tod["signal"][name]
        m = hp.read_map(path, field=i, dtype=np.float64)
        seen = m != hp.UNSEEN
        high = seen & (np.abs(lat) >= 30.0)
        assert high.any()
        assert r["stream_min_K"] == pytest.approx(g.min(), rel=1e-12)
        assert r["stream_max_K"] == pytest.approx(g.max(), rel=1e-12)
        assert r["stream_rms_K"] == pytest.approx(np.sqrt(np.mean(g ** 2)), rel=1e-12)
        assert r["map_min_K"] == pytest.approx(m[seen].min(), rel=1e-12)
        assert r["map_max_K"] == pytest.approx(m[seen].max(), rel=1e-12)
        assert r["map_rms_K"] == pytest.approx(np.sqrt(np.mean(m[seen] ** 2)), rel=1e-12)
        assert r["map_max_abs_b_ge_30deg_K"] == pytest.approx(m[high].max(), rel=1e-12)
        fractions[name] = r["integrated_fraction"]
    assert sum(fractions.values()) == pytest.approx(1.0, abs=1e-12)
    # the reference pattern (README): ~0.6 % in 1.2-5 deg, ~1 % beyond 5 deg
    assert fractions["intermediate"] == pytest.approx(0.006, rel=0.1)
    assert fractions["far"] == pytest.approx(0.01, rel=0.1)


# ------------------------------------------------------------------ harmonic vs direct
def test_direct_engine_agrees_with_harmonic(run_dir, tod, tmp_path):
    """Per region, |G_harmonic - G_direct| <= 1e-3 of the region's peak |G|.

    The settings that make this hold at test size (band-limited sky at l <= 47 = lmax,
    kmax = lmax for the asymmetric regions, direct nside 512 / 2048 / 64) and why are
    explained at ``cli_runs.SMALL_SETTINGS``.  Measured: main 9.2e-5, intermediate 7.5e-4,
    far 2.2e-4 of the peak.
    """
    out = tmp_path / "direct"
    rc = run_main(["-q", "run", "--out", str(out), "--engine", "direct", "--no-figures", *set_args()])
    assert rc == 0
    with h5py.File(out / "tod.h5", "r") as f:
        assert f.attrs["engine"] == "direct"
        for k in ("theta", "phi", "psi", "pixel"):
            np.testing.assert_array_equal(f["pointing"][k][()], tod[k])
        direct = {k: f["signal"][k][()] for k in REGIONS}
    assert load_config(out / "config.toml").engine.kind == "direct"
    errors = {}
    for name in REGIONS:
        h = tod["signal"][name]
        peak = np.max(np.abs(h))
        errors[name] = float(np.max(np.abs(direct[name] - h)) / peak)
    print("harmonic vs direct, max |difference| / peak:", errors)
    assert all(e <= 1e-3 for e in errors.values()), errors


# ------------------------------------------------------------------ atomic writes under Ctrl-C
def _wait_for(predicate, proc, timeout: float, what: str) -> None:
    t_end = time.monotonic() + timeout
    while not predicate():
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"the run ended (rc {proc.returncode}) before {what}:\n{err}")
        if time.monotonic() > t_end:
            proc.kill()
            proc.communicate()
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.02)


def _assert_clean(out: Path) -> None:
    assert not temporaries(out), f"temporary files left: {temporaries(out)}"
    for p in out.rglob("*"):
        if p.is_file():
            assert_complete_product(p)


def test_ctrl_c_during_run_leaves_no_partial_file(tmp_path):
    """SIGINT ~1.5 s into a run that takes several seconds (direct engine at nside 2048)."""
    out = tmp_path / "out"
    cmd = script() + ["-q", "run", "--out", str(out), "--engine", "direct", *set_args()]
    proc = subprocess.Popen(cmd, env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # The directory is created after start-up and configuration, just before the simulation.
    _wait_for(out.exists, proc, 60.0, "the output directory appeared")
    time.sleep(1.5)
    assert proc.poll() is None, "the run finished too fast to be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    _assert_clean(out)
    assert not (out / "summary.json").exists()  # it was interrupted before the end


# Run the CLI with healpy.write_map replaced by a writer that leaves half a FITS file
# at the temporary name and then blocks, so that Ctrl-C lands in the middle of a write.
_PARTIAL_WRITE_CHILD = textwrap.dedent("""
    import sys, time
    import healpy

    def stuck_write_map(filename, *args, **kwargs):
        with open(filename, "wb") as fh:
            fh.write(b"SIMPLE  =                    T / truncated" + b" " * 1000)
        time.sleep(120)

    healpy.write_map = stuck_write_map
    from gsc_harmonic.cli import main
    sys.exit(main(sys.argv[1:]))
""")


def test_ctrl_c_during_a_file_write_leaves_no_partial_file(tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", _PARTIAL_WRITE_CHILD, "-q", "run", "--out", str(out), "--no-figures",
           *set_args(), "--set", "beam.pattern=gaussian"]
    proc = subprocess.Popen(cmd, env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for(lambda: out.exists() and any(p.name.startswith(".maps.fits.tmp-") for p in out.iterdir()),
              proc, 90.0, "maps.fits was being written")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    # written before the interrupt: complete; being written: nothing at its final name
    assert {p.name for p in out.iterdir()} == {"run.json", "config.toml", "tod.h5"}
    assert json.loads((out / "run.json").read_text())["status"] == "incomplete"  # marked so (file_formats.md)
    _assert_clean(out)


# ------------------------------------------------------------------ user GRASP files + ecliptic FITS sky
FWHM_RAD = np.radians(33.0 / 60.0)
LOBE_AMP = 1e-5                      # far lobe, relative to the main-beam peak (-50 dB)
LOBE_THETA, LOBE_SIG_T, LOBE_SIG_P = np.radians(90.0), np.radians(10.0), np.radians(20.0)
SKY_LMAX = 24                        # band limit of the test sky
SKY_NSIDE = 32                       # >= 2 SKY_LMAX: map2alm of the ecliptic map is accurate


def _lobe(theta, phi):
    dphi = (np.asarray(phi) + np.pi) % (2.0 * np.pi) - np.pi
    return LOBE_AMP * np.exp(-0.5 * ((theta - LOBE_THETA) / LOBE_SIG_T) ** 2 - 0.5 * (dphi / LOBE_SIG_P) ** 2)


@pytest.fixture(scope="module")
def user_files(tmp_path_factory):
    """GRASP files of a Gaussian main beam plus a weak far lobe, and an ecliptic FITS sky."""
    from gsc_harmonic.beams.analytic import GaussianPattern
    from gsc_harmonic.beams.grasp_sampling import sample_cut, sample_uv_grd

    root = tmp_path_factory.mktemp("user_files")
    gauss = GaussianPattern(FWHM_RAD)

    def pattern(theta, phi):
        return gauss.power(theta, phi) + _lobe(theta, phi)

    (root / "beams").mkdir()
    sample_uv_grd(pattern, root / "beams" / "main.grd", du=0.0005, umax=0.025)        # theta <= 1.43 deg
    sample_cut(pattern, root / "beams" / "intermediate.cut", 0.1, 10.0, 6.0)
    sample_cut(pattern, root / "beams" / "far.cut", 0.5, 10.0, 180.0)

    # Band-limited galactic sky (l <= 24, C_l ~ (l + 1)^-2, no monopole), fixed seed.
    rng = np.random.default_rng(20010101)
    ell = np.arange(SKY_LMAX + 1)
    cl = 1e-8 / (ell + 1.0) ** 2
    cl[0] = 0.0
    l_idx, m_idx = hp.Alm.getlm(SKY_LMAX)
    sig = np.sqrt(cl[l_idx])
    alm_g = sig * np.where(m_idx == 0, rng.normal(size=l_idx.size),
                           (rng.normal(size=l_idx.size) + 1j * rng.normal(size=l_idx.size)) / np.sqrt(2.0))
    map_g = hp.alm2map(alm_g, SKY_NSIDE, lmax=SKY_LMAX)
    map_e = hp.Rotator(coord=["G", "E"]).rotate_map_alms(map_g, use_pixel_weights=False)
    hp.write_map(str(root / "sky_ecl.fits"), map_e, coord="E", column_units="K", overwrite=True,
                 dtype=np.float64)
    return {"root": root, "alm_g": alm_g, "gauss": gauss}


def _user_config(root: Path, *, coord_line: str) -> Path:
    cfg = root / f"run_{'coord' if coord_line else 'header'}.toml"
    cfg.write_text(textwrap.dedent(f"""\
        [scan]
        n_spin = {N_SPIN}
        n_samples = {N_SAMPLES}
        [beam]
        main = "beams/main.grd"
        intermediate = "beams/intermediate.cut"
        far = "beams/far.cut"
        [sky]
        source = "sky_ecl.fits"
        {coord_line}
        [engine]
        lmax = [63, 63, 31]
        kmax = [4, 8, 8]
        """), encoding="utf-8")
    return cfg


def _check_user_run(user_files, cfg: Path, tmp_path: Path, monkeypatch) -> None:
    from scipy.integrate import trapezoid

    import ducc0

    from gsc_harmonic.beams.analytic import gaussian_solid_angle

    root = user_files["root"]
    elsewhere = tmp_path / "elsewhere"     # relative paths must resolve against the config's dir
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    out = tmp_path / "out"
    rc = run_main(["-q", "run", str(cfg), "--out", str(out), "--no-figures"])
    assert rc == 0
    resolved = load_config(out / "config.toml")
    assert resolved.beam.main == str(root / "beams" / "main.grd")
    assert resolved.beam.far == str(root / "beams" / "far.cut")
    assert resolved.sky.source == str(root / "sky_ecl.fits")
    with h5py.File(out / "tod.h5", "r") as f:
        theta, phi = f["pointing/theta"][()], f["pointing/phi"][()]
        g = {k: f["signal"][k][()] for k in REGIONS}
    summ = json.loads((out / "summary.json").read_text(encoding="utf-8"))

    # Independent normalisation: exact Gaussian solid angle + the lobe on a fine (theta, phi) grid.
    gauss = user_files["gauss"]
    omega_main = gaussian_solid_angle(gauss.sigma_rad)      # the 1.2 deg cut loses exp(-13) of it
    th = np.linspace(0.0, np.pi, 4001)
    ph = np.linspace(0.0, 2.0 * np.pi, 2001)[:-1]
    lobe_ring = _lobe(th[:, None], ph[None, :]).mean(axis=1) * 2.0 * np.pi * np.sin(th)
    omega_lobe = trapezoid(lobe_ring, th)
    norm = omega_main + omega_lobe
    assert summ["regions"]["main"]["integrated_fraction"] == pytest.approx(omega_main / norm, rel=1e-4)
    assert summ["regions"]["far"]["integrated_fraction"] == pytest.approx(omega_lobe / norm, rel=1e-3)

    # Expected main stream: the galactic sky smoothed by the Gaussian at the beam centre, times the
    # main-beam fraction.  Synthesised at the pointings straight from the *galactic* a_lm, so the
    # package's E -> G rotation of the file is checked too.
    alm_s = hp.almxfl(user_files["alm_g"], gauss.beam_window(SKY_LMAX))
    loc = np.ascontiguousarray(np.stack([theta.ravel(), phi.ravel()], -1))
    t_smooth = ducc0.sht.synthesis_general(alm=alm_s[None, :], spin=0, lmax=SKY_LMAX, loc=loc,
                                           epsilon=1e-13)[0].reshape(theta.shape)
    expect = t_smooth * omega_main / norm
    peak = np.max(np.abs(g["main"]))
    # Measured 8.5e-5 of the peak (healpy's 3-iteration map2alm in rotate_map_alms, uv-grid
    # bilinear interpolation); a wrong frame or rotation sense gives O(1).
    assert np.max(np.abs(g["main"] - expect)) <= 1e-3 * peak
    for name in REGIONS:
        assert np.all(np.isfinite(g[name]))


def test_user_grasp_files_and_ecliptic_sky(user_files, tmp_path, monkeypatch):
    cfg = _user_config(user_files["root"], coord_line='coord = "E"')
    _check_user_run(user_files, cfg, tmp_path, monkeypatch)


def test_ecliptic_sky_frame_from_header_alone(user_files, tmp_path, monkeypatch):
    # docs/conventions.md #13: sky.coord (default "G") is the frame only when the header does not say;
    # the file's COORDSYS = 'E' must win without the config repeating it.
    cfg = _user_config(user_files["root"], coord_line="")
    _check_user_run(user_files, cfg, tmp_path, monkeypatch)
