"""Benchmark: the region split against one full-pattern interpolator, on one pattern, sky and scan.

Numbers are measured here, printed and saved as JSON; nothing is asserted (docs/performance.md).

    python validate/benchmark_regions.py --json validate-out/benchmark_regions.json
    python validate/benchmark_regions.py --full-memory-limit-gib 4.5 --repeat 1   # a small machine

What a peer user does for a 4 pi pattern is one interpolator at (lmax of the main beam, kmax of
the far sidelobes); the split gives each region its own (lmax, kmax).  The case:

* pattern: the analytic reference pattern (:class:`gsc_harmonic.beams.reference.ReferencePattern`)
  with its 2a spillover lobe (theta = 88 deg) narrowed in azimuth to
  sigma_phi = sqrt(2 ln 1000) sin(88 deg) / ``--lobe-k`` (0.83 deg for 256; level raised to keep its
  integral), so that the far sidelobes need azimuthal orders up to ~``--lobe-k``; ``--lobe-k 0``
  keeps the reference pattern as it is;
* sky: :func:`gsc_harmonic.sky.galaxy.galaxy30` at nside 512, unsmoothed, band limit ``--sky-lmax``
  (1024): power up to l = 1024;
* scan: the first ``--samples`` samples of the Planck-like scan's first detector;
* split: regions at 1.2 and 5 deg (sharp), (lmax, kmax) per region from ``--main``,
  ``--intermediate``, ``--far``; full: one region [0, 180 deg] at ``--full`` (1024, 256); one
  epsilon and float64 for all.

Each interpolator set is built in a fresh process: set-up (b_lk quadrature + ducc0 cube) and
interpolation of all samples are timed (fastest of ``--repeat``), and the peak resident set
(VmHWM) less the resident set before the set-up is its memory.  Accuracy: on ``--direct``
samples (those where each region's |G_r| and the total peak, and seeded random ones) the direct
pixel sum (:func:`gsc_harmonic.convolve.direct.convolve_direct`) per region at
``--direct-nside`` (and at half of it, to show the reference's own convergence) is the
reference; errors are max |G - G_direct| over those samples, relative to the peak |G| of the
total signal over all samples (and, for the split, to each region's own peak).

The full interpolator is built only if its predicted peak (the ducc0 cube,
``interpolator_memory_bytes``, + 1.5 GiB) is below ``--full-memory-limit-gib`` (default:
available memory less 2 GiB).  Otherwise the two largest full-pattern interpolators (lmax of
``--full``, kmax from ``--extrapolate-kmax``) that fit are built and measured, the full
pattern's b_lk quadrature at the full's (lmax, kmax) is timed, and the full's ducc0 set-up is
scaled from the largest by the ratio of the cubes (the set-up per cube GiB of both is kept to
show it is constant), its memory is the largest's plus the difference of the cubes, and its
interpolation time the largest's: labelled "extrapolated" in the table and the JSON.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchmark_peers import machine_info, rss_mib, run_in_child

from gsc_harmonic.io.atomic import write_json

GIB = float(2**30)
REGION_NAMES = ("main", "intermediate", "far")


def pair(text: str) -> tuple[int, int]:
    """'lmax,kmax' -> (lmax, kmax)."""
    lmax, kmax = (int(v) for v in text.split(","))
    return lmax, kmax


def pattern(lobe_k: int):
    """The reference pattern, its 2a lobe narrowed in azimuth to need k up to ``lobe_k`` (0: unchanged).

    The lobe's azimuthal profile exp(-phi^2 sin^2 theta / (2 sigma_phi^2)) has Fourier
    amplitudes exp(-k^2 sigma_phi^2 / (2 sin^2 theta)), which fall to 1e-3 of the first at
    k = ``lobe_k`` for sigma_phi = sqrt(2 ln 1000) sin(theta) / lobe_k.
    """
    from gsc_harmonic.beams.reference import ReferencePattern, default_parameters

    par = default_parameters()
    if lobe_k <= 0:
        return ReferencePattern(par)
    lobes = list(par.lobes)
    lobe = lobes[0]
    sigma_phi = np.sqrt(2.0 * np.log(1e3)) * np.sin(lobe.theta) / lobe_k
    lobes[0] = dataclasses.replace(lobe, level=lobe.level * lobe.sigma_phi / sigma_phi, sigma_phi=sigma_phi,
                                   label=lobe.label + f" (narrowed to k <= {lobe_k})")
    return ReferencePattern(dataclasses.replace(par, lobes=tuple(lobes)))


def regions(lobe_k: int, split: bool) -> list:
    """The three regions (split at 1.2 and 5 deg) or the one full-sphere region ``full``."""
    from gsc_harmonic.beams.regions import DEFAULT_EDGES, split_regions

    p = pattern(lobe_k)
    return split_regions(p, DEFAULT_EDGES, names=REGION_NAMES) if split else split_regions(p, (), names=["full"])


def prepare(work: Path, sky_lmax: int, n: int, nthreads: int) -> None:
    """Sky a_lm (kept in ``work`` between runs) and the pointings."""
    from gsc_harmonic.scan.planck import PlanckScan
    from gsc_harmonic.sky.galaxy import galaxy30

    f = work / f"sky_galaxy30_l{sky_lmax}.npy"
    if not f.exists():
        np.save(f, galaxy30(nside=512, fwhm_deg=0.0, lmax=sky_lmax).alm(sky_lmax))
    scan = PlanckScan()
    np.save(work / "ptg.npy", scan.pointing(0, n, scan.detectors[0], nthreads=nthreads))


def build_and_run(work: Path, tag: str, split: bool, settings: list[tuple[int, int]], lobe_k: int, sky_lmax: int,
                  eps: float, nthreads: int, repeat: int, _unused: None = None) -> dict:
    """Child process: build the interpolators ``repeat`` times, interpolate all samples, keep the outputs."""
    from gsc_harmonic.convolve.harmonic import (
        HarmonicEngine,
        HarmonicSettings,
        interpolator_memory_bytes,
    )
    from gsc_harmonic.sky.base import Sky

    sky = Sky(alm=np.load(work / f"sky_galaxy30_l{sky_lmax}.npy"), name="galaxy30 unsmoothed")
    ptg = np.load(work / "ptg.npy")
    regs = regions(lobe_k, split)
    sts = [HarmonicSettings(lmax=lm, kmax=km, epsilon=eps, precision="float64", nthreads=nthreads)
           for lm, km in settings]
    base = rss_mib("VmRSS")
    setup, interp = [], []
    for _ in range(repeat):
        eng = None
        t0 = time.perf_counter()
        eng = HarmonicEngine(sky, regs, sts, npoints=ptg.shape[0])
        setup.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        g = eng.convolve_pointing(ptg, check=False)
        interp.append(time.perf_counter() - t0)
    peak = rss_mib()
    np.savez(work / f"out_{tag}.npz", **g)
    cube = sum(interpolator_memory_bytes(s.lmax, s.kmax, eps, npoints=ptg.shape[0]) for s in sts)
    per_region = {r.name: {"lmax": s.lmax, "kmax": s.kmax, "beam_alm_s": eng.timings[f"{r.name}/beam_alm_s"],
                               "interpolator_setup_s": eng.timings[f"{r.name}/interpolator_setup_s"],
                               "cube_gib": interpolator_memory_bytes(s.lmax, s.kmax, eps, npoints=ptg.shape[0]) / GIB}
                  for r, s in zip(regs, sts)}
    return {"status": "ok", "setup_s": min(setup), "interpol_s": min(interp), "added_rss_gib": (peak - base) / 1024.0,
                "peak_rss_gib": peak / 1024.0, "cube_gib": cube / GIB, "norm": eng.norm, "regions": per_region,
                "n_samples": int(ptg.shape[0]), "extrapolated": False}


def pick_subset(g: dict, n_direct: int, seed: int = 7) -> list[int]:
    """Samples of each region's and the total's peak |G|, then seeded random ones: ``n_direct`` in all."""
    total = sum(g.values())
    picks = [int(np.argmax(np.abs(v))) for v in g.values()] + [int(np.argmax(np.abs(total)))]
    rng = np.random.default_rng(seed)
    order = list(dict.fromkeys(picks))
    while len(order) < n_direct:
        k = int(rng.integers(total.size))
        if k not in order:
            order.append(k)
    return sorted(order[:n_direct])


def direct_reference(work: Path, subset: list[int], lobe_k: int, sky_lmax: int, nsides: list[int],
                     norm: float) -> dict:
    """Direct pixel sums per region on the subset at ``nsides`` and at half of each."""
    from gsc_harmonic.convolve.direct import convolve_direct
    from gsc_harmonic.scan.planck import PlanckScan
    from gsc_harmonic.sky.base import Sky

    scan = PlanckScan()
    frames = scan.beam_frames(np.asarray(subset, dtype=np.int64), scan.detectors[0], coord="G")
    sky = Sky(alm=np.load(work / f"sky_galaxy30_l{sky_lmax}.npy"), name="galaxy30 unsmoothed")
    out = {}
    for r, ns in zip(regions(lobe_k, True), nsides):
        for nside in (ns, ns // 2):
            t0 = time.perf_counter()
            val = convolve_direct(frames, sky, r, nside=nside, norm=norm)
            out[f"{r.name}@{nside}"] = {"values": val.tolist(), "seconds": time.perf_counter() - t0}
    return out


def accuracy_model(work: Path, lobe_k: int, sky_lmax: int, settings: list[tuple[int, int]], peaks: dict,
                   norm: float, nthreads: int, full: tuple[int, int], full_ks: list[int]) -> dict:
    """The project's accuracy model (:class:`gsc_harmonic.planner.accuracy.AccuracyModel`): the predicted
    maximum truncation error / the region's peak of each region's settings and of cheaper neighbours
    (lmax 3/4, kmax 1/2), and of the far region at the full interpolator's lmax and the kmax of ``full_ks``,
    from b_lk at (sky lmax, largest kmax) and the peaks over all samples."""
    from gsc_harmonic.beams.expand import region_beam_alm
    from gsc_harmonic.planner.accuracy import AccuracyModel

    kref = max(k for _, k in settings)
    blm = {r.name: region_beam_alm(r, sky_lmax, kref, nthreads=nthreads)[0] for r in regions(lobe_k, True)}
    model = AccuracyModel(np.load(work / f"sky_galaxy30_l{sky_lmax}.npy"), blm, norm,
                          {r: peaks[r] for r in REGION_NAMES}, sky_lmax, kref)
    out = {}
    for name, (lm, km) in zip(REGION_NAMES, settings):
        cands = sorted({(lm, km), (max(km, 3 * lm // 4), km), (lm, km // 2)})
        out[name] = {f"{a},{b}": model.estimate(name, a, b) for a, b in cands}
    # what the full interpolator's kmax leaves of the far sidelobes' stream (its lmax truncates nothing there)
    out["far at the full's lmax"] = {f"{full[0]},{k}": model.estimate("far", full[0], k)
                                     for k in sorted({*full_ks, full[1]}) if k <= kref}
    return out


def errors(g: dict, subset: list[int], direct: dict, nsides: list[int], peaks: dict) -> dict:
    """max |G - G_direct| on the subset relative to the total's and the far region's peak (and, for the
    split, each region's error relative to its own peak), at each direct nside."""
    idx = np.asarray(subset)
    res = {}
    for level, name in ((0, "direct_nside"), (1, "direct_half_nside")):
        d = {r: np.asarray(direct[f"{r}@{ns >> level}"]["values"]) for r, ns in zip(REGION_NAMES, nsides)}
        err = float(np.abs(sum(v[idx] for v in g.values()) - sum(d.values())).max())
        row = {"total_over_total_peak": err / peaks["total"], "total_over_far_peak": err / peaks["far"]}
        if set(g) == set(REGION_NAMES):
            row["regions_over_own_peak"] = {r: float(np.abs(g[r][idx] - d[r]).max() / peaks[r]) for r in REGION_NAMES}
        res[name] = row
    return res


def extrapolate(measured: list[dict], cube_gib: float, blk: dict) -> dict:
    """The full interpolator from the largest measured one at a smaller kmax: its b_lk quadrature as
    measured at the full's (lmax, kmax) (``blk``), the ducc0 set-up scaled by the cube size (one
    SHT per plane pair of psi), the memory its own plus the difference of the cubes, and the
    interpolation time as measured (one interpolation per sample whatever the cube)."""
    big = max(measured, key=lambda m: m["cube_gib"])
    reg = big["regions"]["full"]
    per_gib = {f"kmax {m['kmax']}": m["regions"]["full"]["interpolator_setup_s"] / m["cube_gib"] for m in measured}
    setup = blk["seconds"] + reg["interpolator_setup_s"] * cube_gib / big["cube_gib"]
    marginal = None  # the same through the slope of the two largest (a fixed part left out): a lower value
    if len(measured) >= 2:
        a, b = sorted(measured, key=lambda m: m["cube_gib"])[-2:]
        ya, yb = (m["regions"]["full"]["interpolator_setup_s"] for m in (a, b))
        slope = (yb - ya) / (b["cube_gib"] - a["cube_gib"])
        marginal = blk["seconds"] + yb + slope * (cube_gib - b["cube_gib"])
    rss = max(blk["added_rss_gib"], big["added_rss_gib"] + cube_gib - big["cube_gib"])
    return {"status": "ok", "extrapolated": True, "from_kmax": big["kmax"], "cube_gib": cube_gib, "setup_s": setup,
            "setup_s_marginal": marginal, "added_rss_gib": rss, "interpol_s": big["interpol_s"],
            "n_samples": big["n_samples"], "beam_alm_s": blk["seconds"],
            "interpolator_setup_s_per_cube_gib": per_gib}


def beam_alm_cost(lobe_k: int, lmax: int, kmax: int, nthreads: int) -> dict:
    """Child process: time and memory of the full pattern's b_lk quadrature at (lmax, kmax)."""
    from gsc_harmonic.beams.expand import region_beam_alm

    base = rss_mib("VmRSS")
    region = regions(lobe_k, False)[0]
    t0 = time.perf_counter()
    region_beam_alm(region, lmax, kmax, nthreads=nthreads)
    return {"status": "ok", "seconds": time.perf_counter() - t0, "added_rss_gib": (rss_mib() - base) / 1024.0}


def available_gib() -> float:
    """MemAvailable of /proc/meminfo, GiB (0 where unknown)."""
    try:
        with open("/proc/meminfo") as fh:
            return next(int(ln.split()[1]) for ln in fh if ln.startswith("MemAvailable:")) / 2**20
    except (OSError, StopIteration):
        return 0.0


def run_full(args, work: Path, common: tuple) -> tuple[dict, list[dict]]:
    """The full interpolator measured where it fits, else extrapolated from the largest that fit."""
    from gsc_harmonic.convolve.harmonic import interpolator_memory_bytes

    lmax, kmax = args.full
    limit = args.full_memory_limit_gib if args.full_memory_limit_gib else max(available_gib() - 2.0, 0.0)

    def predicted(k):
        return interpolator_memory_bytes(lmax, k, args.epsilon, npoints=args.samples) / GIB + 1.5

    if predicted(kmax) <= limit:
        full = run_in_child(build_and_run, work, "full", False, [(lmax, kmax)], *common)
        full.update(kmax=kmax, memory_limit_gib=limit)
        return full, []
    fits = [k for k in sorted(args.extrapolate_kmax) if k < kmax and predicted(k) <= limit][-2:]
    measured = []
    for k in fits:
        m = run_in_child(build_and_run, work, f"full_k{k}", False, [(lmax, k)], *common)
        m["kmax"] = k
        measured.append(m)
        print(f"full-pattern interpolator at ({lmax}, {k}): {m.get('status')}", flush=True)
    ok = [m for m in measured if m.get("status") == "ok"]
    if not ok:
        return {"status": f"not built: predicted {predicted(kmax):.1f} GiB > limit {limit:.1f} GiB, and no "
                    f"smaller one fits"}, measured
    blk = run_in_child(beam_alm_cost, args.lobe_k, lmax, kmax, common[3])
    if blk.get("status") != "ok":
        return {"status": f"b_lk of the full pattern: {blk.get('status')}"}, measured
    full = extrapolate(ok, interpolator_memory_bytes(lmax, kmax, args.epsilon, npoints=args.samples) / GIB, blk)
    full.update(kmax=kmax, memory_limit_gib=limit,
                reason=f"predicted peak {predicted(kmax):.1f} GiB > limit {limit:.1f} GiB")
    return full, measured


def print_table(res: dict) -> None:
    """The results table (docs/performance.md, the region split)."""
    print(f"{'interpolators':<36}{'set-up s':>10}{'interp s':>10}{'total s':>10}{'added RSS GiB':>15}"
          f"{'cube GiB':>10}{'err/peak':>10}")
    rows = [("split " + "+".join(f"({v['lmax']},{v['kmax']})" for v in res["split"]["regions"].values()),
             res["split"])]
    rows += [(f"full ({res['full_settings'][0]},{m['kmax']})", m) for m in res["full_measured"]]
    rows.append((f"full {tuple(res['full_settings'])}" + (" extrap." if res["full"].get("extrapolated") else ""),
                 res["full"]))
    for label, m in rows:
        if m.get("status") != "ok":
            print(f"{label:<36}{m.get('status')}")
            continue
        e = m.get("errors", {}).get("direct_nside", {})
        err = e.get("total_over_total_peak")
        print(f"{label:<36}{m['setup_s']:>10.1f}{m['interpol_s']:>10.1f}{m['setup_s'] + m['interpol_s']:>10.1f}"
              f"{m['added_rss_gib']:>15.2f}{m['cube_gib']:>10.2f}{'' if err is None else f'{err:.1e}':>10}")
    r = res["ratios"]
    if r:
        print(f"split / full: memory {r['memory']:.3f}, set-up {r['setup']:.3f}, interpolation "
              f"{r['interpol']:.2f}, set-up + interpolation {r['total']:.3f} ({res['inputs']['samples']} samples); "
              f"split / full total <= 1/10 up to {r['n_at_one_tenth']:.3g} samples, < 1 up to {r['n_at_one']:.3g}")
        if "setup_marginal" in r:
            print(f"  with the full's set-up extrapolated through the marginal slope instead: set-up "
                  f"{r['setup_marginal']:.3f}, set-up + interpolation {r['total_marginal']:.3f}")
    for name, est in res.get("accuracy_model", {}).items():
        print(f"accuracy model, {name} (lmax,kmax: predicted max error / own peak): "
              + ", ".join(f"({k}) {v:.1e}" for k, v in est.items()))
    e = res["split"].get("errors", {})
    for lvl, row in e.items():
        own = ", ".join(f"{k} {v:.1e}" for k, v in row.get("regions_over_own_peak", {}).items())
        print(f"split vs direct ({lvl}): total {row['total_over_total_peak']:.1e} of the total's peak; "
              f"per region, of its own peak: {own}")


def ratios(split: dict, full: dict, n: int) -> dict:
    """split / full for memory, set-up, interpolation and both, and the sample counts where the
    split's set-up + interpolation reaches 1/10 and 1 of the full's (linear in samples)."""
    if split.get("status") != "ok" or full.get("status") != "ok":
        return {}
    rs, rf = split["interpol_s"] / n, full["interpol_s"] / full["n_samples"]  # s per sample

    def crossing(f):  # split_setup + N rs = f (full_setup + N rf)
        den = rs - f * rf
        return float("inf") if den <= 0 else max((f * full["setup_s"] - split["setup_s"]) / den, 0.0)

    tf = full["setup_s"] + rf * n
    out = {"memory": split["added_rss_gib"] / full["added_rss_gib"], "cube": split["cube_gib"] / full["cube_gib"],
           "setup": split["setup_s"] / full["setup_s"], "interpol": rs / rf,
           "total": (split["setup_s"] + split["interpol_s"]) / tf, "n_at_one_tenth": crossing(0.1),
           "n_at_one": crossing(1.0)}
    if full.get("setup_s_marginal"):
        out["setup_marginal"] = split["setup_s"] / full["setup_s_marginal"]
        out["total_marginal"] = (split["setup_s"] + split["interpol_s"]) / (full["setup_s_marginal"] + rf * n)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=2_000_000)
    ap.add_argument("--epsilon", type=float, default=1e-4)
    # main and intermediate: lmax 1024 (the sky's band, which the narrow main beam and the sharp 1.2 deg edge
    # need) and the smallest kmax the accuracy model predicts within 1e-3 of the region's own peak
    # (main (1024, 2): 1.1e-4, (1024, 1) of the intermediate: 8.5e-9; printed with their neighbours)
    ap.add_argument("--main", type=pair, default=(1024, 2), help="lmax,kmax of the main beam [0, 1.2 deg]")
    ap.add_argument("--intermediate", type=pair, default=(1024, 1), help="lmax,kmax of [1.2, 5 deg]")
    ap.add_argument("--far", type=pair, default=(256, 256), help="lmax,kmax of [5, 180 deg]")
    ap.add_argument("--full", type=pair, default=(1024, 256), help="lmax,kmax of the one full-pattern interpolator")
    ap.add_argument("--lobe-k", type=int, default=256, help="azimuthal order the narrowed 2a lobe needs (0: none)")
    ap.add_argument("--sky-lmax", type=int, default=1024)
    ap.add_argument("--direct", type=int, default=12, help="samples checked against the direct sums")
    ap.add_argument("--direct-nside", default="1024,1024,512", help="direct nside of main, intermediate, far")
    ap.add_argument("--full-memory-limit-gib", type=float, default=None,
                    help="largest predicted peak of an interpolator to build (default: available memory - 2 GiB)")
    ap.add_argument("--extrapolate-kmax", type=lambda s: [int(v) for v in s.split(",")], default=[32, 64, 128],
                    help="kmax of the full-pattern interpolators to extrapolate from when the full does not fit")
    ap.add_argument("--no-model", action="store_true", help="skip the accuracy model's predictions")
    ap.add_argument("--nthreads", type=int, default=0, help="threads (0: all cores)")
    ap.add_argument("--repeat", type=int, default=3, help="timings are the fastest of this many builds and runs")
    ap.add_argument("--workdir", type=Path, default=None, help="inputs and outputs (default: a temporary directory)")
    ap.add_argument("--label", default="", help="a note stored with the results, e.g. 'shared machine, provisional'")
    ap.add_argument("--json", type=Path, default=Path("validate-out/benchmark_regions.json"))
    args = ap.parse_args()
    nthreads = args.nthreads or os.cpu_count() or 1
    nsides = [int(v) for v in args.direct_nside.split(",")]
    tmp = None if args.workdir else tempfile.TemporaryDirectory(prefix="gsc_regions_")
    work = Path(args.workdir or tmp.name)
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    prepare(work, args.sky_lmax, args.samples, nthreads)
    inputs = {"samples": args.samples, "epsilon": args.epsilon, "precision": "float64", "lobe_k": args.lobe_k,
                  "sky": "galaxy30, nside 512, unsmoothed", "sky_lmax": args.sky_lmax, "nthreads": nthreads, "repeat": args.repeat,
                  "direct_samples": args.direct, "direct_nside": nsides, "prepare_s": time.perf_counter() - t0,
                  "pattern": regions(args.lobe_k, False)[0].pattern.params.lobes[0].label}
    common = (args.lobe_k, args.sky_lmax, args.epsilon, nthreads, args.repeat, None)
    split = run_in_child(build_and_run, work, "split", True, [args.main, args.intermediate, args.far], *common)
    print(f"split: {split.get('status')}", flush=True)
    full, measured = run_full(args, work, common)
    print(f"full: {full.get('status')}", flush=True)
    res = {"benchmark": "regions", "date": datetime.datetime.now().isoformat(timespec="seconds"), "label": args.label,
               "machine": machine_info(), "command": " ".join([Path(sys.executable).name] + sys.argv), "inputs": inputs,
               "full_settings": list(args.full), "split": split, "full": full, "full_measured": measured,
               "ratios": ratios(split, full, args.samples)}
    if split.get("status") == "ok":
        g = dict(np.load(work / "out_split.npz"))
        peaks = {k: float(np.abs(v).max()) for k, v in g.items()}
        peaks["total"] = float(np.abs(sum(g.values())).max())
        subset = pick_subset(g, args.direct)
        t0 = time.perf_counter()
        direct = direct_reference(work, subset, args.lobe_k, args.sky_lmax, nsides, split["norm"])
        res.update(peaks=peaks, subset=subset, direct=direct, direct_s=time.perf_counter() - t0)
        split["errors"] = errors(g, subset, direct, nsides, peaks)
        if not args.no_model:
            res["accuracy_model"] = accuracy_model(work, args.lobe_k, args.sky_lmax,
                                                   [args.main, args.intermediate, args.far], peaks, split["norm"],
                                                   nthreads, args.full, args.extrapolate_kmax)
        for m in measured + ([full] if not full.get("extrapolated") else []):
            f = work / ("out_full.npz" if m is full else f"out_full_k{m['kmax']}.npz")
            if m.get("status") == "ok" and f.exists():
                m["errors"] = errors(dict(np.load(f)), subset, direct, nsides, peaks)
    print_table(res)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    write_json(args.json, res)
    print(f"wrote {args.json}")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
