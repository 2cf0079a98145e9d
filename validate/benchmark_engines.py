"""Benchmark: samples/s of each engine per region, and the peak memory of the harmonic set-up.

Numbers are measured here, printed and saved as JSON; nothing is asserted.

    python validate/benchmark_engines.py                      # paper defaults
    python validate/benchmark_engines.py --harmonic-samples 2000000 --direct-samples 300

* harmonic: set-up time (b_lk + Interpolator) per region, then ``interpol`` rate on
  scan-ordered pointings of the paper's geometry (more rings than the paper so that
  the timing is not dominated by call overhead), and the end-to-end rate
  (frames -> Euler angles -> interpol -> normalise).
* direct: the pixel-sum rate per region at its default nside on the first samples.
* memory: peak resident set size of a fresh process that builds the default
  regions' interpolators (the data cubes dominate), and ducc0's own cube size
  estimate (``ConvolverPlan``).
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import resource
import time
from pathlib import Path



def _rss_mib() -> float:
    """Peak resident set of this process, MiB: VmHWM of /proc/self/status where there is one
    (``ru_maxrss`` of a spawned child starts from its parent's peak)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _setup_only(queue, overrides, npoints):
    from gsc_harmonic.config import apply_overrides, load_config
    from gsc_harmonic.convolve.harmonic import HarmonicEngine
    from gsc_harmonic.pipeline.paper_run import build_regions, build_sky, harmonic_settings

    cfg = apply_overrides(load_config(None), overrides) if overrides else load_config(None)
    regions = build_regions(cfg.beam)
    sky = build_sky(cfg.sky)
    before = _rss_mib()
    t0 = time.perf_counter()
    eng = HarmonicEngine(sky, regions, harmonic_settings(cfg), npoints=npoints)
    queue.put(dict(rss_before_setup_mib=before, peak_rss_mib=_rss_mib(), setup_s=time.perf_counter() - t0,
                   timings=eng.timings))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--set", dest="overrides", action="append", default=[], help="section.key=value")
    ap.add_argument("--harmonic-samples", type=int, default=2_000_000)
    ap.add_argument("--direct-samples", type=int, default=1000)
    ap.add_argument("--out", type=Path, default=Path("validate-out/benchmark"))
    args = ap.parse_args()

    from gsc_harmonic.beams.regions import region_integral
    from gsc_harmonic.config import apply_overrides, load_config
    from gsc_harmonic.convolve.direct import convolve_direct
    from gsc_harmonic.conventions import frames_to_euler
    from gsc_harmonic.convolve.harmonic import HarmonicEngine, interpolator_memory_bytes
    from gsc_harmonic.scan.paper import ScanGeometry
    from gsc_harmonic.pipeline.paper_run import build_regions, build_sky, harmonic_settings
    from gsc_harmonic.scan.from_config import scan_from_config

    cfg = apply_overrides(load_config(None), args.overrides) if args.overrides else load_config(None)
    result: dict = {"config_overrides": args.overrides}

    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    n_paper = cfg.scan.n_spin * cfg.scan.n_samples
    p = ctx.Process(target=_setup_only, args=(q, args.overrides, n_paper))
    p.start()
    mem = q.get()
    p.join()
    settings = harmonic_settings(cfg)
    mem["ducc0_cube_estimate_mib"] = {
        r: interpolator_memory_bytes(s.lmax, s.kmax, s.epsilon, s.precision, npoints=n_paper) / 2**20
        for r, s in zip(cfg.region_names, settings)}
    result["harmonic_setup_memory"] = mem

    regions = build_regions(cfg.beam)
    norm = float(sum(region_integral(r) for r in regions))
    sky = build_sky(cfg.sky)
    g = scan_from_config(cfg.scan)
    n_samples = g.n_samples
    n_spin = max(1, args.harmonic_samples // n_samples)
    big = ScanGeometry(alpha=g.alpha, theta_b=g.theta_b, phi_b=g.phi_b, n_spin=n_spin, n_samples=n_samples)
    t0 = time.perf_counter()
    frames = big.beam_frames().reshape(-1, 3, 3)
    t_frames = time.perf_counter() - t0
    eng = HarmonicEngine(sky, regions, settings, norm=norm, npoints=frames.shape[0])
    t0 = time.perf_counter()
    ptg = frames_to_euler(frames)
    t_euler = time.perf_counter() - t0
    harm = {}
    for r in regions:
        t0 = time.perf_counter()
        eng._interp[r.name].interpol(ptg)  # bare ducc0 call on the same pointings
        t_bare = time.perf_counter() - t0
        harm[r.name] = dict(bare_interpol_samples_per_s=frames.shape[0] / t_bare,
                            setup_s=eng.timings[f"{r.name}/beam_alm_s"] + eng.timings[f"{r.name}/interpolator_setup_s"])
    t0 = time.perf_counter()
    eng.convolve_pointing(frames_to_euler(frames))
    t_e2e = time.perf_counter() - t0
    result["harmonic"] = dict(n_samples=frames.shape[0], frames_s=t_frames, euler_s=t_euler,
                              end_to_end_all_regions_s=t_e2e,
                              end_to_end_samples_per_s=frames.shape[0] / (t_frames + t_e2e), regions=harm)

    from gsc_harmonic.pipeline.paper_run import compute_signals
    from gsc_harmonic.sky.base import Sky

    paper_frames = g.beam_frames()
    t0 = time.perf_counter()
    compute_signals(paper_frames, sky, regions, engine="harmonic", settings=settings, norm=norm)
    t_paper_h = time.perf_counter() - t0
    small = paper_frames.reshape(-1, 3, 3)[:: max(1, n_paper // args.direct_samples)][: args.direct_samples]
    direct = {}
    t_paper_d = 0.0
    for r, e in zip(regions, cfg.region_engines()):
        sky_n = Sky(map=sky.map(e.direct_nside), name=sky.name)  # synthesised outside the timing
        t0 = time.perf_counter()
        convolve_direct(small, sky_n, r, nside=e.direct_nside, norm=norm)
        dt = time.perf_counter() - t0
        direct[r.name] = dict(nside=e.direct_nside, n_samples=small.shape[0], samples_per_s=small.shape[0] / dt)
        t_paper_d += n_paper / direct[r.name]["samples_per_s"]
    result["direct"] = direct
    result["paper_case"] = dict(n_samples=n_paper, harmonic_signals_s_incl_setup=t_paper_h,
                                direct_signals_s_extrapolated=t_paper_d, speedup=t_paper_d / t_paper_h)

    print(f"harmonic set-up: peak RSS {mem['peak_rss_mib']:.0f} MiB (before set-up {mem['rss_before_setup_mib']:.0f} "
          f"MiB), {mem['setup_s']:.1f} s; ducc0 cube estimates (MiB): "
          + ", ".join(f"{k} {v:.0f}" for k, v in mem["ducc0_cube_estimate_mib"].items()))
    print(f"harmonic, {frames.shape[0]} scan-ordered samples: frames {t_frames:.2f} s, Euler {t_euler:.2f} s, "
          f"end-to-end (3 regions) {frames.shape[0] / (t_frames + t_e2e):.3g} samples/s")
    for k, v in harm.items():
        print(f"  {k:>14s}: bare interpol {v['bare_interpol_samples_per_s']:.3g} samples/s, set-up {v['setup_s']:.1f} s")
    for k, v in direct.items():
        print(f"direct {k:>14s} (nside {v['nside']}): {v['samples_per_s']:.3g} samples/s")
    pc = result["paper_case"]
    print(f"paper case ({n_paper} samples): harmonic {pc['harmonic_signals_s_incl_setup']:.1f} s measured "
          f"(b_lk + interpolators + interpolation); direct {pc['direct_signals_s_extrapolated']:.0f} s "
          f"(extrapolated from the rates above); speed-up {pc['speedup']:.0f}x")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "benchmark_engines.json").write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out / 'benchmark_engines.json'}")


if __name__ == "__main__":
    main()
