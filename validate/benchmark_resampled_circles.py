"""Benchmark: resampled circles against ring sets and the brute-force time line (planck preset, maps only).

Numbers are measured here, printed and saved as JSON; nothing is asserted.

    python validate/benchmark_resampled_circles.py                    # 20 and 60 days
    python validate/benchmark_resampled_circles.py --days 2 --brute-days 2

Three missions of the same length, two horns (LFI27M, LFI28M: theta_B 4.3466 deg, psi_pol +-67.4 deg),
the configuration's regions, sky, lmax / kmax and epsilon, ``write_tod = false``, in one process
(the pattern and the sky are built once and shared):

* ``ring_set``: 32.5 Hz (1950 samples per spin): ring sets, one circle interpolated per period;
* ``circles``: 32.51 Hz (1950.6 samples per spin: the phases do not repeat every spin, but every
  5 spins, 9753 samples, 12 times per period), ring-set reuse on: resampled circles
  (``gsc_harmonic.pipeline.mission.circle_resampling``), each period's first repeat computed;
* ``general``: 32.5123 Hz (1950.738 samples per spin, 117044.28 per period: the phases never
  repeat), ring-set reuse on: resampled circles, every sample's pointing, pixel and binning;
* ``brute``: 32.51 Hz, ring-set reuse off: every sample interpolated (the reference).

Each mission gets its own engine, built with its own ``npoints`` hint
(``mission_npoints(scan, reuse, lmax)``), and is streamed by ``stream_mission`` into a fresh
file.  Reported per run: the engine's set-up, the streaming (``stream_mission``'s
``total_s``) and its stages; ratios to the ring-set run of the same length, streaming alone and
set-up + streaming, measured in this one run.  ``--brute-days`` limits the brute force to the
lengths listed, ``--general-days`` the 32.5123 Hz case.  On a shared machine the absolute
numbers drift; the ratios pair runs made minutes apart.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

TWO_HORNS = ['scan.detector_names=["LFI27M", "LFI28M"]', "scan.detector_theta_b_deg=[4.3466, 4.3466]",
             "scan.detector_phi_b_deg=[153.6074, 206.3926]", "scan.detector_psi_pol_deg=[67.4, -67.4]"]
MODES = {"ring_set": (32.5, True), "circles": (32.51, True), "general": (32.5123, True), "brute": (32.51, False)}


def _cfg(days: float, rate: float, reuse: bool, nthreads: int):
    from gsc_harmonic.config import RunConfig, apply_overrides

    return apply_overrides(RunConfig(), ["scan.preset=planck", f"scan.mission_days={days!r}",
                                         f"scan.sample_rate_hz={rate!r}",
                                         f"mission.ring_set_reuse={'true' if reuse else 'false'}",
                                         "mission.write_tod=false", f"engine.nthreads={nthreads}", *TWO_HORNS])


def one(mode: str, days: float, regions, sky, tmp: Path, nthreads: int) -> dict:
    """One mission: engine set-up and streaming, seconds and stages."""
    from gsc_harmonic.convolve.harmonic import HarmonicEngine
    from gsc_harmonic.pipeline.mission import mission_npoints, stream_mission
    from gsc_harmonic.pipeline.paper_run import harmonic_settings
    from gsc_harmonic.scan.from_config import scan_from_config

    rate, reuse = MODES[mode]
    cfg = _cfg(days, rate, reuse, nthreads)
    scan = scan_from_config(cfg.scan)
    settings = harmonic_settings(cfg)
    hint = mission_npoints(scan, reuse, lmax=max(s.lmax for s in settings))
    t0 = time.perf_counter()
    engine = HarmonicEngine(sky, regions, settings, npoints=hint)
    setup = time.perf_counter() - t0
    path = tmp / f"{mode}_{days:g}.h5"
    res = stream_mission(scan, engine, path, options=cfg.mission, nside=cfg.output.nside, progress=False,
                         nthreads=nthreads)
    path.unlink()
    t = res.timings
    return {"mode": mode, "days": days, "sample_rate_hz": rate, "ring_set_reuse": reuse, "layout": res.layout,
            "samples": res.samples, "interpolated": res.computed_samples, "npoints_hint": hint,
            "setup_s": setup, "stream_s": t["total_s"], "setup_plus_stream_s": setup + t["total_s"],
            "stages_s": {k: t[k] for k in ("pointing_s", "interpol_s", "maps_s", "write_s", "commit_s")},
            "ns_per_sample": {k: t[k] / res.samples * 1e9 for k in ("pointing_s", "interpol_s", "maps_s")}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--days", type=float, nargs="+", default=[20.0, 60.0])
    ap.add_argument("--brute-days", type=float, nargs="*", default=[20.0],
                    help="lengths at which the brute force also runs (default 20 days only)")
    ap.add_argument("--general-days", type=float, nargs="*", default=[20.0],
                    help="lengths at which the never-repeating 32.5123 Hz case also runs (default 20 days only)")
    ap.add_argument("--nthreads", type=int, default=0, help="engine.nthreads (0 = all cores)")
    ap.add_argument("--label", default="", help="e.g. 'shared machine, provisional'")
    ap.add_argument("--out", type=Path, default=Path("validate-out/benchmark_resampled_circles"))
    args = ap.parse_args()

    import ducc0

    from gsc_harmonic.io.atomic import write_json
    from gsc_harmonic.pipeline.paper_run import build_regions, build_sky

    cfg = _cfg(args.days[0], 32.5, True, args.nthreads)
    t0 = time.perf_counter()
    regions, sky = build_regions(cfg.beam), build_sky(cfg.sky)
    report = {"label": args.label, "machine": {"cpus": os.cpu_count(), "ducc0": ducc0.__version__},
              "pattern_sky_s": time.perf_counter() - t0, "detectors": TWO_HORNS,
              "lmax": [r.lmax for r in cfg.region_engines()], "kmax": [r.kmax for r in cfg.region_engines()],
              "epsilon": cfg.engine.epsilon, "runs": [], "ratios": {}}
    with tempfile.TemporaryDirectory(prefix="gsc_circles_bench_") as tmp:
        for days in args.days:
            modes = (["ring_set", "circles"] + (["general"] if days in args.general_days else [])
                     + (["brute"] if days in args.brute_days else []))
            runs = {m: one(m, days, regions, sky, Path(tmp), args.nthreads) for m in modes}
            report["runs"] += list(runs.values())
            base = runs["ring_set"]
            ratios = {f"{m}_over_ring_set_{k}": runs[m][k] / base[k] for m in modes[1:]
                      for k in ("stream_s", "setup_plus_stream_s")}
            if "brute" in runs:
                ratios["brute_over_circles_stream_s"] = runs["brute"]["stream_s"] / runs["circles"]["stream_s"]
            report["ratios"][f"{days:g}_days"] = ratios
            for m in modes:
                r = runs[m]
                print(f"[{days:g} d] {m:8s} setup {r['setup_s']:6.1f} s, stream {r['stream_s']:7.1f} s "
                      f"(pointing {r['ns_per_sample']['pointing_s']:.0f}, interpolation "
                      f"{r['ns_per_sample']['interpol_s']:.0f}, maps {r['ns_per_sample']['maps_s']:.0f} ns/sample)",
                      flush=True)
            print(f"[{days:g} d] " + ", ".join(f"{k} {v:.2f}" for k, v in ratios.items()), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"saved {write_json(args.out / 'benchmark_resampled_circles.json', report)}")


if __name__ == "__main__":
    main()
