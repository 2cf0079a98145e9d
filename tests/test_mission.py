"""Mission streaming: chunked HDF5 + running maps, ring-set reuse, resume after an interruption; each stage alone."""
import json
import os
import signal
import time
from concurrent.futures import ThreadPoolExecutor

import h5py
import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.beams.analytic import EllipticalGaussianPattern, SchematicPattern
from gsc_harmonic.beams.regions import split_regions
from gsc_harmonic.config import MissionConfig, RunConfig, apply_overrides
from gsc_harmonic.convolve.harmonic import HarmonicEngine, HarmonicSettings
from gsc_harmonic.io.atomic import read_json
from gsc_harmonic.maps.binning import UNSEEN, coadd, pixel_of_pointing
from gsc_harmonic.pipeline.mission import (
    FORMAT, MISSION_FILE, PARTIAL_FILE, ChunkPlan, MissionState, expand_ring_set, read_iqu_maps, read_maps,
    read_signal, run_mission, stream_mission,
)
from gsc_harmonic.config.scan_section import PLANCK_DETECTORS
from gsc_harmonic.io.maps_fits import read_iqu_maps_fits
from gsc_harmonic.maps.pol_binning import bin_pol_streams, coadd_iqu
from gsc_harmonic.pipeline.mission.binning import bin_chunk
from gsc_harmonic.pipeline.mission import commit as commit_module
from gsc_harmonic.pipeline.mission.commit import commit_chunk, complete_file
from gsc_harmonic.pipeline.mission.compute import Chunk, ChunkComputer
from gsc_harmonic.pipeline.mission.interpolate import interpolate_chunk
from gsc_harmonic.pipeline.mission.layout import check_resumable, create_mission_file, default_identity, read_state
from gsc_harmonic.pipeline.mission.mpi import chunks_of_rank, receive_chunk, send_chunks, wait_for_start
from gsc_harmonic.pipeline.mission.pointing import ChunkPointing
from gsc_harmonic.pipeline.mission.writer import write_chunk
from gsc_harmonic.pipeline.summary import run_summary, stream_summary
from gsc_harmonic.scan.planck import Detector, PlanckScan
from gsc_harmonic.sky.base import Sky

NSIDE = 8
# 1 Hz sampling, 60 s spin, 600 s periods: 60 samples per spin, 10 spins per period, 5 periods
SCAN = PlanckScan(sample_rate=1.0, spin_period=60.0, pointing_period=600.0, mission_duration=5 * 600.0)
#: the same scan with the four polarized 30 GHz radiometers of the planck preset's default
LFI30 = tuple(Detector(d.name, np.radians(d.theta_b_deg), np.radians(d.phi_b_deg), np.radians(d.psi_pol_deg))
              for d in PLANCK_DETECTORS)
POL_SCAN = PlanckScan(sample_rate=1.0, spin_period=60.0, pointing_period=600.0, mission_duration=5 * 600.0,
                      detectors=LFI30)


@pytest.fixture(scope="module")
def engine():
    """Small harmonic engine: elliptical (psi-dependent) main beam, schematic side lobes, random sky."""
    lmax = 24
    rng = np.random.default_rng(20010101)  # module-scoped: its own seeded generator
    n = hp.Alm.getsize(lmax)
    ls, ms = hp.Alm.getlm(lmax, np.arange(n))
    alm = 1e-4 * (rng.normal(size=n) + 1j * rng.normal(size=n)) / (1.0 + ls)
    alm[ms == 0] = alm[ms == 0].real
    pats = [EllipticalGaussianPattern(np.radians(3.0), 1.5, 0.3), SchematicPattern(), SchematicPattern()]
    regions = split_regions(pats, edges=np.radians([4.0, 20.0]), names=("main", "intermediate", "far"))
    settings = [HarmonicSettings(lmax, 6, 1e-10), HarmonicSettings(lmax, 8, 1e-10), HarmonicSettings(lmax, 8, 1e-10)]
    return HarmonicEngine(Sky(alm=alm, name="random"), regions, settings)


def _stream(engine, path, scan=SCAN, **kw):
    opts = dict(chunk_periods=2, ring_set_reuse=True, write_tod=True, write_pointing=True)
    opts.update(kw.pop("options", {}))
    return stream_mission(scan, engine, path, options=MissionConfig(**opts), nside=NSIDE, progress=False, **kw)


def _contents(path):
    """Every dataset (bytes) and root attribute of an HDF5 file."""
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
        attrs = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in f.attrs.items()}
    return out, attrs


def _brute_force(engine, scan=SCAN):
    """Time line of every detector and region straight from the engine, and the pointing."""
    out, ptg = {}, {}
    for d in scan.detectors:
        ptg[d.name] = scan.pointing(0, scan.n_samples, d)
        out[d.name] = engine.convolve_pointing(ptg[d.name])
    return out, ptg


def _assert_maps_equal_brute_force(res, ref, ptg, scan=SCAN, regions=None):
    """The result's maps = co-add of every brute-force sample: hits exactly, means to round-off."""
    pix = np.concatenate([pixel_of_pointing(ptg[d.name][:, 0], ptg[d.name][:, 1], NSIDE) for d in scan.detectors])
    for r in regions or res.regions:
        want, hits = coadd(pix, np.concatenate([ref[d.name][r] for d in scan.detectors]), NSIDE)
        np.testing.assert_array_equal(res.hits, hits)
        seen = hits > 0
        np.testing.assert_allclose(res.maps[r][seen], want[seen], rtol=1e-12, atol=0)
        assert np.all(res.maps[r][~seen] == hp.UNSEEN)


def test_time_line_equals_engine_on_the_whole_mission(engine, tmp_path):
    res = _stream(engine, tmp_path / "m.h5", options=dict(ring_set_reuse=False), prefetch=True)
    assert res.layout == "timeline" and res.complete and res.chunks_done == res.n_chunks == 3
    ref, ptg = _brute_force(engine)
    with h5py.File(tmp_path / "m.h5", "r") as f:
        assert f["signal/lfi30_a/main"].compression == "gzip"  # "auto": time lines are gzipped
        assert f["signal/lfi30_a/main"].chunks == (600,)  # one pointing period per HDF5 chunk
        for d in SCAN.detectors:
            np.testing.assert_array_equal(f[f"pointing/{d.name}/theta"][()], ptg[d.name][:, 0])
            np.testing.assert_array_equal(f[f"pointing/{d.name}/pixel"][()],
                                          pixel_of_pointing(ptg[d.name][:, 0], ptg[d.name][:, 1], NSIDE))
            for r in res.regions:
                # chunked evaluation = one call on the whole mission (interpolation is per sample)
                np.testing.assert_allclose(f[f"signal/{d.name}/{r}"][()], ref[d.name][r], rtol=1e-13, atol=0)
    # maps: the spins of each period are added before binning (the pointing repeats every spin)
    _assert_maps_equal_brute_force(res, ref, ptg)


def test_ring_set_reuse_equals_brute_force(engine, tmp_path):
    rings = _stream(engine, tmp_path / "rings.h5")
    assert rings.layout == "ring_set" and rings.computed_samples == 2 * 5 * 60
    ref, ptg = _brute_force(engine)
    with h5py.File(tmp_path / "rings.h5", "r") as f:
        assert f["signal/lfi30_a/far"].shape == (5, 60) and f.attrs["spins_per_period"] == 10
        assert f["signal/lfi30_a/far"].compression is None  # "auto": ring sets are stored plain
    for d in SCAN.detectors:
        for r in rings.regions:
            line = read_signal(tmp_path / "rings.h5", d.name, r)
            peak = np.max(np.abs(ref[d.name][r]))
            assert np.max(np.abs(line - ref[d.name][r])) <= 1e-12 * peak
            # partial reads expand the same way
            np.testing.assert_array_equal(read_signal(tmp_path / "rings.h5", d.name, r, 611, 1234), line[611:1234])
    # maps: the ring weights reproduce the brute-force co-add
    _assert_maps_equal_brute_force(rings, ref, ptg)
    m, h = read_maps(tmp_path / "rings.h5")
    np.testing.assert_array_equal(h, rings.hits)
    np.testing.assert_array_equal(m["far"], rings.maps["far"])
    # per detector: maps/<det> is the co-add of that detector's brute-force samples alone (ring weights:
    # the same sums in another order, hence 1e-12 as above)
    for d in SCAN.detectors:
        md, hd = read_maps(tmp_path / "rings.h5", detector=d.name)
        pix = pixel_of_pointing(ptg[d.name][:, 0], ptg[d.name][:, 1], NSIDE)
        for r in rings.regions:
            want, hits = coadd(pix, ref[d.name][r], NSIDE)
            np.testing.assert_array_equal(hd, hits)
            seen = hits > 0
            np.testing.assert_allclose(md[r][seen], want[seen], rtol=1e-12, atol=0)
            assert np.all(md[r][~seen] == hp.UNSEEN)
    # and the time-line run writes the same maps
    line = _stream(engine, tmp_path / "line.h5", options=dict(ring_set_reuse=False, write_tod=False))
    for r in rings.regions:
        np.testing.assert_allclose(line.maps[r], rings.maps[r], rtol=1e-12, atol=0)


def test_expand_ring_set():
    rings = np.arange(6).reshape(2, 3)
    np.testing.assert_array_equal(expand_ring_set(rings, 2), [0, 1, 2, 0, 1, 2, 3, 4, 5, 3, 4, 5])


class Stop(KeyboardInterrupt):
    pass


def _interrupt_after(k):
    def hook(done, total):
        if done == k:
            raise Stop
    return hook


@pytest.mark.parametrize("reuse, precision, scan", [(True, "float64", SCAN), (False, "float32", SCAN),
                                                     (True, "float64", POL_SCAN), (False, "float64", POL_SCAN)],
                         ids=["rings", "line", "rings-pol", "line-pol"])
def test_resume_after_interrupt_gives_the_same_file(engine, tmp_path, reuse, precision, scan):
    opts = dict(ring_set_reuse=reuse, tod_precision=precision)
    _stream(engine, tmp_path / "whole.h5", scan=scan, options=opts)
    with pytest.raises(Stop):
        _stream(engine, tmp_path / "cut.h5", scan=scan, options=opts, on_chunk=_interrupt_after(1))
    with h5py.File(tmp_path / "cut.h5", "r") as f:
        assert f.attrs["chunks_done"] == 1 and not f.attrs["complete"]
        assert "maps" not in f
        assert ("state/pol_ata" in f) == (scan is POL_SCAN)  # four angles: the I, Q, U state too
    res = _stream(engine, tmp_path / "cut.h5", scan=scan, options=opts, resume=True)
    # chunks 1 and 2 (periods 2-4) were computed again, for every detector
    assert res.complete and res.computed_samples == 3 * (60 if reuse else 600) * len(scan.detectors)
    assert (res.pol is not None) == (scan is POL_SCAN)
    a, attrs_a = _contents(tmp_path / "whole.h5")
    b, attrs_b = _contents(tmp_path / "cut.h5")
    assert attrs_a == attrs_b
    assert a.keys() == b.keys()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)  # bit for bit
    assert a[f"signal/{scan.detectors[1].name}/main"].dtype == np.dtype(precision)


def test_ctrl_c_leaves_a_resumable_file(engine, tmp_path):
    # a real SIGINT: KeyboardInterrupt lands wherever the main thread is in the next chunk
    _stream(engine, tmp_path / "whole.h5")

    def hook(done, total):
        if done == 1:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        _stream(engine, tmp_path / "cut.h5", on_chunk=hook)
        time.sleep(5)  # pragma: no cover - the signal arrives before the run ends
    with h5py.File(tmp_path / "cut.h5", "r") as f:
        assert 1 <= f.attrs["chunks_done"] < 3
    _stream(engine, tmp_path / "cut.h5", resume=True)
    a, _ = _contents(tmp_path / "whole.h5")
    b, _ = _contents(tmp_path / "cut.h5")
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_interrupt_between_data_and_commit_is_not_double_counted(engine, tmp_path, monkeypatch):
    # an exception after the chunk's data and the new state slot but before chunks_done: resume
    # must recompute that chunk from the previous slot, not add it twice
    _stream(engine, tmp_path / "whole.h5")
    calls = {"n": 0}
    real = h5py.File.flush

    def failing_flush(self):
        calls["n"] += 1
        if calls["n"] == 3:  # 1: creation, 2: after chunk 1, 3: after chunk 2's attribute write
            self.attrs["chunks_done"] = 1  # as if the attribute had not been written yet
            raise Stop
        return real(self)

    monkeypatch.setattr(h5py.File, "flush", failing_flush)
    with pytest.raises(Stop):
        _stream(engine, tmp_path / "cut.h5")
    monkeypatch.setattr(h5py.File, "flush", real)
    _stream(engine, tmp_path / "cut.h5", resume=True)
    a, _ = _contents(tmp_path / "whole.h5")
    b, _ = _contents(tmp_path / "cut.h5")
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_resume_refuses_a_different_run(engine, tmp_path):
    with pytest.raises(Stop):
        _stream(engine, tmp_path / "m.h5", on_chunk=_interrupt_after(1))
    other = PlanckScan(sample_rate=1.0, spin_period=60.0, pointing_period=600.0, mission_duration=5 * 600.0,
                       lambda0=0.1)
    with pytest.raises(ValueError, match="different configuration"):
        _stream(engine, tmp_path / "m.h5", scan=other, resume=True)


def test_maps_only_and_disabled_reuse(engine, tmp_path):
    scan = PlanckScan(sample_rate=1.37, spin_period=60.0, pointing_period=600.0, mission_duration=3 * 600.0)
    # the brute-force time line (with reuse: resampled circles, tests/test_circle_resampling.py)
    res = _stream(engine, tmp_path / "m.h5", scan=scan,
                  options=dict(write_tod=False, write_pointing=False, ring_set_reuse=False))
    assert res.layout == "timeline"  # 82.2 samples per spin: phases do not repeat
    with h5py.File(tmp_path / "m.h5", "r") as f:
        assert "signal" not in f and "pointing" not in f and f.attrs["complete"]
    assert int(res.hits.sum()) == 2 * scan.n_samples
    ref, ptg = _brute_force(engine, scan)
    _assert_maps_equal_brute_force(res, ref, ptg, scan, regions=["intermediate"])


def _mission_cfg(**over):
    items = ["scan.preset=planck", "scan.sample_rate_hz=1.0", "scan.pointing_period_s=600.0",
             f"scan.mission_days={4 * 600 / 86400!r}", "mission.chunk_periods=2", "beam.pattern=schematic",
             "sky.nside=16", "engine.lmax=[16, 16, 16]", "engine.kmax=[2, 4, 4]", "output.nside=8",
             "engine.epsilon=1e-8"]
    items += [f"{k}={v}" for k, v in over.items()]
    return apply_overrides(RunConfig(), items)


def test_run_mission_products_and_resume(tmp_path):
    cfg = _mission_cfg()
    whole = run_mission(cfg, tmp_path / "whole", progress=False)
    assert whole.complete and (tmp_path / "whole" / MISSION_FILE).exists()
    assert not (tmp_path / "whole" / PARTIAL_FILE).exists()
    # the default detectors: the four 30 GHz radiometers, at four angles: I, Q, U maps
    assert whole.detectors == ["LFI27M", "LFI27S", "LFI28M", "LFI28S"] and whole.pol is not None
    iqu, hits, header = read_iqu_maps_fits(tmp_path / "whole" / "maps.fits")
    np.testing.assert_array_equal(hits, whole.hits)
    np.testing.assert_array_equal(iqu["far"], whole.pol.maps["far"])
    assert header["RCONDMIN"] == 1e-3 and header["POLCCONV"] == "COSMO"
    summary = read_json(tmp_path / "whole" / "summary.json")
    assert summary["layout"] == "ring_set" and summary["n_samples"] == 4 * 2400
    assert set(summary["regions"]) == {"main", "intermediate", "far"}
    assert summary["polarization"]["rcond_threshold"] == 1e-3 and summary["polarization"]["solved_pixels"] > 0
    assert {"map_q_rms_K", "map_u_rms_K", "map_p_max_K", "stream_p_rms_K"} <= set(summary["regions"]["far"])
    assert (tmp_path / "whole" / "config.toml").read_text().count("[mission]") == 1

    with pytest.raises(Stop):
        run_mission(cfg, tmp_path / "cut", progress=False, on_chunk=_interrupt_after(1))
    assert (tmp_path / "cut" / PARTIAL_FILE).exists() and not (tmp_path / "cut" / MISSION_FILE).exists()
    # resuming with a different configuration is refused; output keys may change
    with pytest.raises(ValueError, match="scan.lambda0_deg"):
        run_mission(_mission_cfg(**{"scan.lambda0_deg": 5.0}), tmp_path / "cut", resume=True, progress=False)
    cut = run_mission(_mission_cfg(**{"output.figures": "false"}), tmp_path / "cut", resume=True, progress=False)
    assert cut.complete
    a, attrs_a = _contents(tmp_path / "whole" / MISSION_FILE)
    b, attrs_b = _contents(tmp_path / "cut" / MISSION_FILE)
    attrs_a.pop("config"), attrs_b.pop("config")  # the TOML text records output.figures
    assert attrs_a == attrs_b
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)  # a fresh engine, the same bits
    # a complete mission resumes to nothing but its products
    again = run_mission(cfg, tmp_path / "whole", resume=True, progress=False)
    assert again.computed_samples == 0
    np.testing.assert_array_equal(again.maps["main"], whole.maps["main"])


def test_run_mission_needs_the_planck_preset(tmp_path):
    with pytest.raises(ValueError, match="planck"):
        run_mission(RunConfig(), tmp_path)
    with pytest.raises(ValueError, match="harmonic"):
        run_mission(_mission_cfg(**{"engine.kind": "direct"}), tmp_path)


# ------------------------------------------------------------------ the stages one by one
def _plan(scan=SCAN, **kw):
    opts = dict(chunk_periods=2, ring_set_reuse=True)
    opts.update(kw)
    return ChunkPlan.from_scan(scan, MissionConfig(**opts), NSIDE)


def test_chunk_plan_bounds_and_weights():
    rings, line = _plan(), _plan(ring_set_reuse=False)
    assert rings.layout == "ring_set" and rings.weight == 10 and rings.fold(0) is None
    assert line.layout == "timeline" and line.weight == 1
    assert line.fold(0) == (2, 10, 60) and line.fold(2) == (1, 10, 60)
    assert [rings.periods(c) for c in range(rings.n_chunks)] == [(0, 2), (2, 4), (4, 5)]
    assert line.samples(1) == (1200, 2400) and line.per_detector(2) == 600 and rings.per_detector(2) == 60
    assert rings.tod_shape == (5, 60) and line.tod_shape == (3000,)
    assert chunks_of_rank(1, 2, 1, 5) == [1, 3] and chunks_of_rank(0, 2, 1, 5) == [2, 4]


@pytest.mark.parametrize("reuse", [True, False])
def test_pointing_stage(reuse):
    plan = _plan(ring_set_reuse=reuse)
    stage = ChunkPointing(SCAN, plan, nthreads=2)
    ptg, pix = stage(1, slot=0)
    for i, d in enumerate(SCAN.detectors):
        want = (SCAN.ring_pointing(np.arange(2, 4), d).reshape(-1, 3) if reuse else SCAN.pointing(1200, 2400, d))
        m = want.shape[0]
        np.testing.assert_array_equal(ptg[i * m:(i + 1) * m], want)
        np.testing.assert_array_equal(pix[i * m:(i + 1) * m], pixel_of_pointing(want[:, 0], want[:, 1], NSIDE))
    if not reuse:  # the two buffers: the next chunk's pointing does not overwrite this one
        keep = ptg.copy()
        stage(2, slot=1)
        np.testing.assert_array_equal(ptg, keep)


def test_interpolate_stage(engine):
    ptg, _ = ChunkPointing(SCAN, _plan())(0)
    sig = interpolate_chunk(engine, ptg, 2)
    m = ptg.shape[0] // 2
    for i in range(2):
        want = engine.convolve_pointing(ptg[i * m:(i + 1) * m])
        for r in want:
            np.testing.assert_array_equal(sig[i][r], want[r])


def _fake_signals(plan, c, seed=3, scan=SCAN):
    rng = np.random.default_rng(seed)
    ptg, pix = ChunkPointing(scan, plan)(c)
    m = pix.size // plan.n_det
    sig = [{r: rng.normal(size=m) for r in ("a", "b")} for _ in range(plan.n_det)]
    if plan.fold_spins is not None:  # a repeating time line: every spin of a period alike
        sig = [{r: np.tile(v.reshape(plan.fold(c))[:, :1, :], (1, plan.fold_spins, 1)).ravel() for r, v in s.items()}
               for s in sig]
    return pix, sig


@pytest.mark.parametrize("reuse", [True, False])
def test_polarized_bin_stage_equals_the_normal_equations_of_the_time_line(reuse):
    opts = MissionConfig(chunk_periods=2, ring_set_reuse=reuse)
    plan = ChunkPlan.from_scan(POL_SCAN, opts, NSIDE, polarized=True)
    ptg, pix = ChunkPointing(POL_SCAN, plan)(1)
    psi = ptg[:, 2].copy()
    _, sig = _fake_signals(plan, 1, scan=POL_SCAN)
    inc = bin_chunk(plan, 1, pix, sig, ["a", "b"], workers=ThreadPoolExecutor(2), psi=psi)
    for x, y in zip(inc, bin_chunk(plan, 1, pix, sig, ["a", "b"], psi=psi)):
        np.testing.assert_array_equal(x, y)  # the threads do not change the arithmetic
    # the intensity sums and hits are the intensity-only plan's, bit for bit
    plain = bin_chunk(ChunkPlan.from_scan(POL_SCAN, opts, NSIDE), 1, pix, sig, ["a", "b"])
    for x, y in zip(inc[:3], plain[:3]):
        np.testing.assert_array_equal(x, y)
    # the normal equations: those of every sample of the time line the chunk stands for, all detectors
    m = pix.size // plan.n_det
    ata, atd = np.zeros((6, plan.npix)), np.zeros((2, 3, plan.npix))
    for i in range(plan.n_det):
        sl = slice(i * m, (i + 1) * m)
        p, q, streams = pix[sl], psi[sl], [sig[i]["a"], sig[i]["b"]]
        if reuse:
            p, q = expand_ring_set(p.reshape(2, 60), 10), expand_ring_set(q.reshape(2, 60), 10)
            streams = [expand_ring_set(v.reshape(2, 60), 10) for v in streams]
        a, d, _ = bin_pol_streams(p, q, streams, plan.npix)
        ata += a
        atd += d
    peak = np.max(np.abs(ata))
    np.testing.assert_allclose(inc.pol_ata, ata, rtol=0, atol=1e-12 * peak)
    np.testing.assert_allclose(inc.pol_atd, atd, rtol=0, atol=1e-12 * np.max(np.abs(atd)))
    with pytest.raises(ValueError, match="needs the chunk's psi"):
        bin_chunk(plan, 1, pix, sig, ["a", "b"])


def test_four_polarized_detectors_ring_sets_equal_time_line_and_brute_force(engine, tmp_path):
    rings = _stream(engine, tmp_path / "rings.h5", scan=POL_SCAN)
    line = _stream(engine, tmp_path / "line.h5", scan=POL_SCAN, options=dict(ring_set_reuse=False, write_tod=False))
    assert rings.layout == "ring_set" and line.layout == "timeline"
    ref, ptg = _brute_force(engine, POL_SCAN)
    # I, Q, U of every sample of every detector, binned apart from the mission's code path
    pix = np.concatenate([pixel_of_pointing(ptg[d.name][:, 0], ptg[d.name][:, 1], NSIDE) for d in POL_SCAN.detectors])
    psi = np.concatenate([ptg[d.name][:, 2] for d in POL_SCAN.detectors])
    want, hits, rcond = coadd_iqu(pix, psi, {r: np.concatenate([ref[d.name][r] for d in POL_SCAN.detectors])
                                             for r in rings.regions}, NSIDE)
    ok = rcond >= 1e-3
    assert 0 < ok.sum() < hits.size  # some pixels solved, some not (a few hours of scan)
    for res in (rings, line):
        np.testing.assert_array_equal(res.hits, hits)
        np.testing.assert_allclose(res.pol.rcond, rcond, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(res.pol.solved, ok)
        for r in res.regions:
            peak = np.max(np.abs(want[r][:, ok]))
            np.testing.assert_allclose(res.pol.maps[r][:, ok], want[r][:, ok], rtol=0, atol=1e-12 * peak)
            assert np.all(res.pol.maps[r][:, ~ok] == UNSEEN)
    for r in rings.regions:  # ring sets = time line
        peak = np.max(np.abs(rings.pol.maps[r][:, ok]))
        np.testing.assert_allclose(rings.pol.maps[r][:, ok], line.pol.maps[r][:, ok], rtol=0, atol=1e-12 * peak)
    iqu, h, rc = read_iqu_maps(tmp_path / "rings.h5")
    np.testing.assert_array_equal(iqu["far"], rings.pol.maps["far"])
    np.testing.assert_array_equal(h, rings.hits)
    np.testing.assert_array_equal(rc, rings.pol.rcond)
    plain = _stream(engine, tmp_path / "intensity.h5", options=dict(write_tod=False))  # one angle: intensity only
    assert plain.pol is None
    with h5py.File(tmp_path / "intensity.h5", "r") as f:
        assert "polarized" not in f.attrs and "state/pol_ata" not in f and "maps/coadd_iqu" not in f
    with pytest.raises(ValueError, match="not a polarized mission"):
        read_iqu_maps(tmp_path / "intensity.h5")


@pytest.mark.parametrize("rate, fold", [(1.37, 2), (1.3711, None)])
def test_four_polarized_detectors_on_a_time_line_that_does_not_repeat_every_spin(engine, tmp_path, rate, fold):
    # 1.37 Hz: 82.2 samples per spin, whole after 5 spins (411 samples, twice per 822-sample period):
    # the repeats are added before binning; 1.3711 Hz: 82.266 per spin, no repeat within a period:
    # every sample binned, detector by detector.  Both against every brute-force sample binned alone
    scan = PlanckScan(sample_rate=rate, spin_period=60.0, pointing_period=600.0, mission_duration=3 * 600.0,
                      detectors=LFI30)
    opts = dict(write_tod=False, write_pointing=False, ring_set_reuse=False)
    assert ChunkPlan.from_scan(scan, MissionConfig(**opts), NSIDE).fold_spins == fold
    res = _stream(engine, tmp_path / "m.h5", scan=scan,  # brute force; resampled circles: test_circle_resampling
                  options=opts)
    assert res.layout == "timeline" and res.pol is not None
    ref, ptg = _brute_force(engine, scan)
    pix = np.concatenate([pixel_of_pointing(ptg[d.name][:, 0], ptg[d.name][:, 1], NSIDE) for d in scan.detectors])
    psi = np.concatenate([ptg[d.name][:, 2] for d in scan.detectors])
    want, hits, rcond = coadd_iqu(pix, psi, np.concatenate([ref[d.name]["main"] for d in scan.detectors]), NSIDE)
    ok = rcond >= 1e-3
    np.testing.assert_array_equal(res.pol.solved, ok)
    assert ok.any()
    np.testing.assert_allclose(res.pol.maps["main"][:, ok], want[:, ok], rtol=0,
                               atol=1e-12 * np.max(np.abs(want[:, ok])))


def test_resume_refuses_a_file_without_the_polarized_state(engine, tmp_path):
    # a file whose state has no I, Q, U sums (an older version's) cannot continue a polarized run
    with pytest.raises(Stop):
        _stream(engine, tmp_path / "m.h5", scan=POL_SCAN, on_chunk=_interrupt_after(1), polarized=False)
    with pytest.raises(ValueError, match="holds no I, Q, U state"):
        _stream(engine, tmp_path / "m.h5", scan=POL_SCAN, resume=True)


@pytest.mark.parametrize("reuse", [True, False])
def test_bin_stage_equals_coadd_of_the_time_line(reuse):
    plan = _plan(ring_set_reuse=reuse)
    pix, sig = _fake_signals(plan, 1)
    sums, hits, stats, pol_ata, pol_atd = bin_chunk(plan, 1, pix, sig, ["a", "b"], workers=ThreadPoolExecutor(2))
    assert pol_ata is None and pol_atd is None  # an intensity-only plan
    m = pix.size // plan.n_det
    serial = bin_chunk(plan, 1, pix, sig, ["a", "b"])
    for x, y in zip((sums, hits, stats), serial):
        np.testing.assert_array_equal(x, y)  # the threads do not change the arithmetic
    for i in range(plan.n_det):
        p, streams = pix[i * m:(i + 1) * m], sig[i]
        if reuse:  # the time line a ring set stands for: each circle spins_per_period times
            p = expand_ring_set(p.reshape(2, 60), 10)
            streams = {r: expand_ring_set(v.reshape(2, 60), 10) for r, v in streams.items()}
        want, want_hits = coadd(p, streams, NSIDE)
        np.testing.assert_array_equal(hits[i], want_hits)
        seen = want_hits > 0
        for j, r in enumerate(("a", "b")):
            np.testing.assert_allclose(sums[i, j, seen] / hits[i, seen], want[r][seen], rtol=1e-12)
            line = streams[r]
            np.testing.assert_allclose(stats[i, j], [line.min(), line.max(), line.sum(), np.sum(line ** 2)],
                                       rtol=1e-12)


@pytest.mark.parametrize("n_det", [1, 2])
def test_bin_stage_without_a_fold_keeps_the_bits_on_threads(n_det):
    # a continuous axis: every sample binned (no fold); each detector's sums run beside the streams'
    # statistics on the workers; the bits do not depend on it
    scan = PlanckScan(sample_rate=1.0, spin_period=60.0, pointing_period=600.0, mission_duration=5 * 600.0,
                      axis_motion="continuous", detectors=SCAN.detectors[:n_det])
    plan = _plan(scan, ring_set_reuse=False)
    assert plan.fold(1) is None and plan.weight == 1
    rng = np.random.default_rng(5)
    _, pix = ChunkPointing(scan, plan)(1)
    m = pix.size // n_det
    regions = ["a", "b", "c"]
    sig = [{r: rng.normal(size=m) * np.exp(rng.uniform(-5, 5, m)) for r in regions} for _ in range(n_det)]
    sums, hits, stats = bin_chunk(plan, 1, pix, sig, regions, workers=ThreadPoolExecutor(2))[:3]
    for x, y in zip((sums, hits, stats), bin_chunk(plan, 1, pix, sig, regions)[:3]):
        np.testing.assert_array_equal(x, y)
    for i in range(n_det):
        p = pix[i * m:(i + 1) * m]
        np.testing.assert_array_equal(hits[i], np.bincount(p, minlength=plan.npix))
        for j, r in enumerate(regions):
            line = sig[i][r]
            np.testing.assert_array_equal(sums[i, j], np.bincount(p, weights=line, minlength=plan.npix))
            assert stats[i, j, 0] == line.min() and stats[i, j, 1] == line.max()
            # any order of additions is within n ulp of the sum of |line| (values spanning e^+-5)
            tol = np.finfo(float).eps * m
            assert abs(stats[i, j, 2] - line.sum()) <= tol * np.sum(np.abs(line))
            assert abs(stats[i, j, 3] - np.sum(line ** 2)) <= tol * np.sum(line ** 2)


def test_state_plus_and_maps():
    st = MissionState.empty(1, 2, 12 * NSIDE ** 2)
    sums = np.zeros((1, 2, st.hits.shape[1]))
    hits = np.zeros((1, st.hits.shape[1]), dtype=np.int64)
    sums[0, :, 5], hits[0, 5] = (6.0, -3.0), 3
    stats = np.array([[[-1.0, 2.0, 3.0, 4.0], [0.0, 1.0, 1.0, 1.0]]])
    new = st.plus(sums, hits, stats)
    assert new.chunks_done == 1 and st.chunks_done == 0 and st.hits.sum() == 0  # the old state is untouched
    np.testing.assert_array_equal(new.plus(sums, hits, stats).stats[0, 0], [-1.0, 2.0, 6.0, 8.0])
    mp, h = new.maps(None)
    assert mp[0, 5] == 2.0 and mp[1, 5] == -1.0 and h[5] == 3
    # an intensity state refuses polarized increments, a polarized one intensity-only increments
    npix = st.hits.shape[1]
    with pytest.raises(ValueError, match="polarized state takes"):
        st.plus(sums, hits, stats, np.zeros((6, npix)), np.zeros((2, 3, npix)))
    with pytest.raises(ValueError, match="polarized state takes"):
        MissionState.empty(1, 2, npix, polarized=True).plus(sums, hits, stats)
    assert np.all(np.delete(mp, 5, axis=1) == UNSEEN)


def test_state_pol_maps_use_the_given_threshold():
    # a polarized state holding the normal equations of three angles 0, delta, 2 delta per pixel (rcond
    # ~ delta^4 / 4, from 2.5e-5 to 0.25); pol_maps(regions, 1e-2) solves exactly the pixels whose rcond
    # (numpy.linalg.cond of the hand-built sum a a^T) is >= 1e-2, the default (1e-3) more of them
    npix = 12 * NSIDE ** 2
    deltas = np.geomspace(0.1, 1.0, 30)
    pix = np.repeat(np.arange(30), 3)
    psi = (deltas[:, None] * np.arange(3)).ravel()
    t, q, u = 1.0 + np.arange(30) / 30, np.linspace(-0.3, 0.3, 30), np.linspace(0.2, -0.1, 30)
    d = t[pix] + q[pix] * np.cos(2 * psi) + u[pix] * np.sin(2 * psi)
    ata, atd, _ = bin_pol_streams(pix, psi, [d], npix)
    zero = (np.zeros((1, 1, npix)), np.zeros((1, npix), dtype=np.int64), np.zeros((1, 1, 4)))
    st = MissionState.empty(1, 1, npix, polarized=True).plus(*zero, ata, atd)
    a = np.stack([np.ones(90), np.cos(2 * psi), np.sin(2 * psi)], 1).reshape(30, 3, 3)
    expected = 1.0 / np.linalg.cond(np.einsum("pki,pkj->pij", a, a))
    assert ((expected >= 1e-3) & (expected < 1e-2)).sum() >= 5 and (expected >= 1e-2).sum() >= 5
    for threshold in (1e-2, None):
        pm = st.pol_maps(["r"]) if threshold is None else st.pol_maps(["r"], threshold)
        want = expected >= (1e-3 if threshold is None else threshold)
        np.testing.assert_array_equal(pm.solved[:30], want)
        assert not pm.solved[30:].any()
        # three exact samples per pixel, amplification <= 1/sqrt(rcond) <= 32: 1e-11 is far below O(1)
        np.testing.assert_allclose(pm.maps["r"][:, :30][:, want], np.stack([t, q, u])[:, want], rtol=0, atol=1e-11)
        assert np.all(pm.maps["r"][:, :30][:, ~want] == UNSEEN)


def test_chunk_plan_progress_positions_add_up_to_the_time_line():
    # the progress bar's total is n_det * n_samples (stream.py); chunk c starts at n_det * (its first
    # sample), and the chunks' steps are their time lines, n_det * (k1 - k0), on either layout
    for plan in (_plan(), _plan(ring_set_reuse=False)):
        assert plan.samples_before(0) == 0
        assert plan.samples_before(plan.n_chunks) == plan.n_det * SCAN.n_samples == 2 * 3000
        for c in range(plan.n_chunks):
            k0, k1 = plan.samples(c)
            assert plan.samples_before(c) == 2 * k0
            assert plan.samples_before(c + 1) - plan.samples_before(c) == 2 * (k1 - k0)


def test_layout_writer_commit_and_readers(engine, tmp_path):
    plan = _plan()
    opts = MissionConfig(chunk_periods=2, write_tod=True, write_pointing=True)
    regs = [r.name for r in engine.regions]
    path = tmp_path / "m.h5"
    with h5py.File(path, "w") as f:
        create_mission_file(f, plan, SCAN, engine, opts, identity="x")
        assert f.attrs["format"] == FORMAT == "gsc_harmonic.mission/1" and f.attrs["layout"] == "ring_set"
        assert f["signal/lfi30_a/main"].shape == (5, 60) and f["state/sum"].shape == (2, 2, 3, 12 * NSIDE ** 2)
        state = read_state(f)
        assert state.chunks_done == 0 and np.all(state.stats[..., 0] == np.inf)
        chunk = ChunkComputer(ChunkPointing(SCAN, plan), engine, plan, opts).chunk(0, *ChunkPointing(SCAN, plan)(0))
        write_chunk(f, plan, 0, chunk, regs, opts)
        with pytest.raises(ValueError, match="chunk 1 after 0"):
            commit_chunk(f, state, chunk, 1)
        new = commit_chunk(f, state, chunk, 0)
        assert f.attrs["chunks_done"] == 1 and read_state(f).chunks_done == 1
        np.testing.assert_array_equal(f["state/sum"][1], new.sums)
        np.testing.assert_array_equal(f["state/sum"][0], state.sums)  # the slot before the chunk is kept
        np.testing.assert_array_equal(f["pointing/lfi30_b/pixel"][0:2], chunk.pix[120:].reshape(2, 60))
    line = read_signal(path, "lfi30_a", "far", 0, 1200)
    np.testing.assert_array_equal(line, expand_ring_set(chunk.sig[0]["far"].reshape(2, 60), 10))
    assert np.all(np.isnan(read_signal(path, "lfi30_a", "far", 1200, 1300)))  # not written yet
    with pytest.raises(ValueError, match="not complete"):
        read_maps(path)
    with h5py.File(path, "r") as f:
        with pytest.raises(ValueError, match="different configuration"):
            check_resumable(f, path, "y")


def test_mpi_protocol_with_a_fake_communicator():
    class Comm:
        def __init__(self):
            self.sent = []

        def bcast(self, obj, root=0):
            return (2, None) if obj is None else obj

        def send(self, obj, dest, tag):
            self.sent.append((dest, tag, obj))

        def recv(self, source, tag):
            assert (source, tag) == (1, 3)
            return Chunk(None, None, None, 0, None, None, None, times=(1.0, 2.0, 3.0))

    comm = Comm()
    assert wait_for_start(comm) == 2
    send_chunks(comm, [(3, "c3"), (5, "c5")])
    assert comm.sent == [(0, 3, "c3"), (0, 5, "c5")]
    assert receive_chunk(comm, 3, 2).times == (0.0, 0.0, 0.0)
    comm.bcast = lambda obj, root=0: (0, "disk full")
    with pytest.raises(ValueError, match="disk full"):
        wait_for_start(comm)


def test_one_summary_for_both_run_kinds():
    nside = 2
    m = np.full(48, UNSEEN)
    m[:4] = [1.0, 2.0, 3.0, 4.0]
    hits = (m != UNSEEN).astype(np.int64)
    s = run_summary({"engine": "x"}, {"a": stream_summary(np.array([1.0, -1.0]))}, {"a": m}, hits, nside,
                    {"a": 0.5}, {"timings_s": {}})
    assert list(s) == ["engine", "observed_pixels", "regions", "timings_s"] and s["observed_pixels"] == 4
    assert s["regions"]["a"] == {"stream_min_K": -1.0, "stream_max_K": 1.0, "stream_rms_K": 1.0, "map_min_K": 1.0,
                                 "map_max_K": 4.0, "map_rms_K": float(np.sqrt(7.5)),
                                 "map_max_abs_b_ge_30deg_K": 4.0, "integrated_fraction": 0.5}
    assert list(run_summary({}, {"a": (0.0, 0.0, None)}, {}, None, nside)["regions"]["a"]) == \
        ["stream_min_K", "stream_max_K", "stream_rms_K"]


def test_pointing_buffers_hold_the_longest_chunk_even_when_it_is_not_the_first():
    # 600.0000008 samples per period (not whole to 1e-9): the first samples are 0, 600, 1201, 1801, 2401,
    # so with one period per chunk chunk 1 (601 samples) is longer than chunk 0 (600).  The pointing stage
    # sizes its buffers by longest_chunk: every chunk must come out whole, equal to PlanckScan.pointing.
    scan = PlanckScan(sample_rate=(600 + 8e-7) / 600.0, spin_period=60.0, pointing_period=600.0,
                      mission_duration=4 * 600.0)
    plan = _plan(scan, chunk_periods=1)
    lengths = np.diff(scan.period_first_sample(np.arange(scan.n_periods + 1)))
    assert lengths[0] < lengths.max()  # the case this test is about
    assert plan.longest_chunk == plan.n_det * lengths.max()
    stage = ChunkPointing(scan, plan)
    for c in range(plan.n_chunks):
        k0, k1 = plan.samples(c)
        ptg, pix = stage(c)
        assert ptg.shape == (plan.n_det * (k1 - k0), 3)
        for i, d in enumerate(scan.detectors):
            np.testing.assert_array_equal(ptg[i * (k1 - k0):(i + 1) * (k1 - k0)], scan.pointing(k0, k1, d))


class Boom(Exception):
    pass


def _boom(*args, **kwargs):
    raise Boom


def _opened_with_chunk0(engine, path, **plan_kw):
    plan = _plan(**plan_kw)
    opts = MissionConfig(chunk_periods=2, write_tod=True, write_pointing=True, **plan_kw)
    f = h5py.File(path, "w")
    create_mission_file(f, plan, SCAN, engine, opts, identity="x")
    chunk = ChunkComputer(ChunkPointing(SCAN, plan), engine, plan, opts).chunk(0, *ChunkPointing(SCAN, plan)(0))
    write_chunk(f, plan, 0, chunk, [r.name for r in engine.regions], opts)
    return f, plan, chunk


# ------------------------------------------------------------------ mutation audit: the commit protocol
def test_a_failed_state_write_leaves_chunks_done_unchanged(engine, tmp_path, monkeypatch):
    # docs/file_formats.md, commit protocol: the state slot first, chunks_done = c + 1 only after it
    f, plan, chunk = _opened_with_chunk0(engine, tmp_path / "m.h5")
    with f:
        state = read_state(f)
        monkeypatch.setattr(commit_module, "write_state", _boom)
        with pytest.raises(Boom):
            commit_chunk(f, state, chunk, 0)
        assert f.attrs["chunks_done"] == 0


def test_a_failed_map_write_leaves_the_file_incomplete(engine, tmp_path, monkeypatch):
    # "complete" is set only once the maps are written
    f, plan, chunk = _opened_with_chunk0(engine, tmp_path / "m.h5")
    with f:
        state = commit_chunk(f, read_state(f), chunk, 0)
        monkeypatch.setattr(commit_module, "write_maps", _boom)
        with pytest.raises(Boom):
            complete_file(f, state, [d.name for d in plan.detectors], [r.name for r in engine.regions], NSIDE)
        assert not f.attrs["complete"]


# ------------------------------------------------------------------ mutation audit: the layout of mission.h5
@pytest.mark.parametrize("reuse", [True, False], ids=["rings", "line"])
def test_created_datasets_filters_fill_values_and_group_attributes(engine, tmp_path, reuse):
    # docs/file_formats.md, mission.h5: "auto" deflates a time line (gzip level 1 with shuffle) and stores a
    # ring set plain; unwritten samples read as NaN (pixel -1); the signal group holds the detector's angles
    plan = _plan(ring_set_reuse=reuse)
    with h5py.File(tmp_path / "m.h5", "w") as f:
        create_mission_file(f, plan, SCAN, engine, MissionConfig(chunk_periods=2, write_tod=True,
                                                                 write_pointing=True, ring_set_reuse=reuse),
                            identity="x")
        d = SCAN.detectors[1]
        g = f[f"signal/{d.name}"]
        assert (g.attrs["theta_b"], g.attrs["phi_b"], g.attrs["psi_pol"]) == (d.theta_b, d.phi_b, d.psi_pol)
        assert g.attrs["units"] == "K"
        p = f[f"pointing/{d.name}"]
        assert p.attrs["units"] == "rad" and p.attrs["coord"] == "G"
        assert p["pixel"].attrs["ordering"] == "RING" and p["pixel"].attrs["nside"] == NSIDE
        for ds in (g["main"], p["theta"], p["pixel"]):
            if reuse:
                assert ds.compression is None and not ds.shuffle
            else:
                assert ds.compression == "gzip" and ds.compression_opts == 1 and ds.shuffle
        assert np.all(np.isnan(g["far"][()])) and np.all(np.isnan(p["psi"][()]))
        assert np.all(p["pixel"][()] == -1)
        assert f["periods/first_sample"].shape == (plan.n_periods + 1,)
        assert f.attrs["samples_per_spin"] == 60 and f.attrs["spins_per_period"] == 10


def test_maps_group_attributes(engine, tmp_path):
    _stream(engine, tmp_path / "m.h5")
    with h5py.File(tmp_path / "m.h5", "r") as f:
        a = f["maps"].attrs
        assert (a["units"], a["coord"], a["nside"], a["ordering"], a["unseen"]) == ("K", "G", NSIDE, "RING", UNSEEN)
        assert f.attrs["complete"] and f.attrs["chunks_done"] == f.attrs["n_chunks"] == 3


def test_check_resumable_refuses_another_format_and_a_polarization_mismatch(engine, tmp_path):
    path = tmp_path / "m.h5"
    with h5py.File(path, "w") as f:
        create_mission_file(f, _plan(), SCAN, engine, MissionConfig(chunk_periods=2), identity="x")
        check_resumable(f, path, "x", polarized=False)  # the same: accepted
        with pytest.raises(ValueError, match="holds no I, Q, U state"):
            check_resumable(f, path, "x", polarized=True)
        f.create_dataset("state/pol_ata", data=np.zeros((2, 6, 12)))
        with pytest.raises(ValueError, match="holds an I, Q, U state .* not polarized"):
            check_resumable(f, path, "x", polarized=False)
        f.attrs["format"] = "gsc_harmonic.mission/0"
        with pytest.raises(ValueError, match=f"is not a {FORMAT} file .*mission/0"):
            check_resumable(f, path, "x")


def test_read_signal_refuses_samples_beyond_the_mission(engine, tmp_path):
    _stream(engine, tmp_path / "m.h5")
    n = SCAN.n_samples
    assert read_signal(tmp_path / "m.h5", SCAN.detectors[0].name, "far", n - 5, n).shape == (5,)
    with pytest.raises(ValueError, match=f"need 0 <= k0 <= k1 <= {n}"):
        read_signal(tmp_path / "m.h5", SCAN.detectors[0].name, "far", n - 5, n + 1)


def test_complete_file_replaces_maps_left_by_a_run_stopped_before_complete(engine, tmp_path):
    # a run stopped inside write_maps leaves part of maps/ with complete = False: completing again rewrites it
    f, plan, chunk = _opened_with_chunk0(engine, tmp_path / "m.h5")
    with f:
        state = commit_chunk(f, read_state(f), chunk, 0)
        f.create_dataset("maps/coadd/main", data=np.full(12 * NSIDE ** 2, 7.0))  # stale, partial
        complete_file(f, state, [d.name for d in plan.detectors], [r.name for r in engine.regions], NSIDE)
        maps, hits = state.maps(None)
        np.testing.assert_array_equal(f["maps/coadd/main"][()], maps[0])
        np.testing.assert_array_equal(f["maps/coadd/hits"][()], hits)
        assert f.attrs["complete"]


def test_samples_per_spin_is_minus_one_when_not_an_integer(engine, tmp_path):
    # docs/file_formats.md: samples_per_spin, spins_per_period are integers, -1 where not an integer
    scan = PlanckScan(sample_rate=1.37, spin_period=60.0, pointing_period=600.0, mission_duration=3 * 600.0)
    opts = MissionConfig(chunk_periods=2, ring_set_reuse=False)
    with h5py.File(tmp_path / "m.h5", "w") as f:
        create_mission_file(f, ChunkPlan.from_scan(scan, opts, NSIDE), scan, engine, opts, identity="x")
        assert f.attrs["samples_per_spin"] == -1 and f.attrs["spins_per_period"] == 10


def test_default_identity_and_caller_attributes(engine, tmp_path):
    # the identity without a configuration holds the nside (another nside: another file); the caller's
    # root attributes (the config text, an identity) override the defaults ("config" = "")
    opts = MissionConfig(chunk_periods=2)
    eight, sixteen = default_identity(SCAN, engine, opts, 8), default_identity(SCAN, engine, opts, 16)
    assert json.loads(eight)["nside"] == 8 and json.loads(sixteen)["nside"] == 16
    with h5py.File(tmp_path / "m.h5", "w") as f:
        create_mission_file(f, _plan(), SCAN, engine, opts, identity="x", attrs={"config": "a = 1\n"})
        assert f.attrs["config"] == "a = 1\n" and f.attrs["identity"] == "x"


# ------------------------------------------------------------------ the time line's deflate: ISA-L at the plan's level
@pytest.mark.parametrize("motion, level", [("stepped", 0), ("continuous", 1)])
def test_time_line_chunks_are_isal_streams_at_the_plans_level(engine, tmp_path, motion, level):
    # pipeline/mission/writer.py: a time line that repeats every spin (stepped axis, 60 samples per spin)
    # is deflated by ISA-L at level 0, one that never repeats (the continuous axis) at level 1; every
    # whole HDF5 chunk (one 600-sample period) is ISA-L's stream of exactly the shuffled bytes HDF5's
    # own filters would compress, so any reader gets the values back
    from isal import isal_zlib

    from gsc_harmonic.pipeline.mission.writer import tod_isal_level

    scan = PlanckScan(sample_rate=1.0, spin_period=60.0, pointing_period=600.0, mission_duration=5 * 600.0,
                      axis_motion=motion)
    _stream(engine, tmp_path / "m.h5", scan=scan, options=dict(ring_set_reuse=False, tod_precision="float32"))
    plan = _plan(ring_set_reuse=False, scan=scan)
    assert tod_isal_level(plan) == level
    ref, _ = _brute_force(engine, scan)
    with h5py.File(tmp_path / "m.h5", "r") as f:
        ds = f["signal/lfi30_a/far"]
        assert ds.compression == "gzip" and ds.shuffle and ds.chunks == (600,)
        values = ds[()]
        np.testing.assert_allclose(values, ref["lfi30_a"]["far"].astype(np.float32), rtol=1e-6, atol=0)
        for s in range(0, scan.n_samples, 600):
            raw = np.ascontiguousarray(values[s:s + 600].view(np.uint8).reshape(-1, 4).T).tobytes()
            _, stored = ds.id.read_direct_chunk((s,))
            assert stored == isal_zlib.compress(raw, level), s
            assert stored != isal_zlib.compress(raw, 1 - level), s  # the level is what tells them apart
