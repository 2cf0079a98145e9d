"""Cost and accuracy planner: memory vs a real allocation, chosen settings vs a converged run, refusals."""
import subprocess
import sys

import ducc0
import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.config import RunConfig, SkyConfig
from gsc_harmonic.conventions import frames_to_euler
from gsc_harmonic.convolve.harmonic import HarmonicEngine, HarmonicSettings
from gsc_harmonic.pipeline.paper_run import build_regions, build_sky
from gsc_harmonic.planner import (
    PlanError,
    check_fits,
    choose_region,
    cube_shape,
    format_plan,
    measure_rates,
    plan,
    plan_command,
    predict_memory,
    predict_times,
)
from gsc_harmonic.planner.accuracy import PRECISION_FLOOR, SAFETY
from gsc_harmonic.scan.from_config import scan_from_config

# A small synthetic case: the reference pattern and the synthetic Galaxy at nside 32
# (band limit 95), so that a converged reference run is cheap.
SMALL = RunConfig(sky=SkyConfig(nside=32))


@pytest.fixture(scope="module")
def small():
    regions = build_regions(SMALL.beam)
    sky = build_sky(SMALL.sky)
    p = plan(SMALL, target=1e-3, regions=regions, sky=sky)
    return regions, sky, p


def test_cube_prediction_is_what_ducc0_allocates():
    # ConvolverPlan with the engine's npoints hint gives the cube exactly; a real Interpolator's
    # resident-set growth matches it within 5 % + 16 MiB (allocator slack, threads' stacks).
    lmax, kmax, eps, npoints = 256, 32, 1e-5, 10**6
    npsi, nth, nph = cube_shape(lmax, kmax, eps, "float64", npoints, nthreads=0)
    cp = ducc0.totalconvolve.ConvolverPlan(lmax=lmax, kmax=kmax, npoints=npoints, epsilon=eps, nthreads=0)
    assert (npsi, nth, nph) == (cp.Npsi(), cp.Ntheta(), cp.Nphi())
    cube, _alm = predict_memory(lmax, kmax, eps, "float64", npoints, nthreads=0)
    assert cube == npsi * nth * nph * 8
    assert predict_memory(lmax, kmax, eps, "float32", npoints, 0)[0] == np.prod(cube_shape(
        lmax, kmax, eps, "float32", npoints, 0)) * 4
    # measured in a fresh interpreter: a process that already freed memory may keep it for reuse
    # (every HarmonicEngine's keep_freed_heap is process-wide), and the cube then fills
    # pages that were resident before it, growing nothing
    code = (
        "import ducc0, numpy as np\n"
        "def rss():\n"
        "    with open('/proc/self/statm') as fh:\n"
        "        return int(fh.read().split()[1]) * 4096\n"
        f"lmax, kmax, eps, npoints = {lmax}, {kmax}, {eps!r}, {npoints}\n"
        "rng = np.random.default_rng(0)\n"
        "sky = rng.normal(size=(lmax + 1) * (lmax + 2) // 2) + 0j\n"
        "beam = rng.normal(size=(kmax + 1) * (2 * lmax + 2 - kmax) // 2) + 0j\n"
        "before = rss()\n"
        "interp = ducc0.totalconvolve.Interpolator(sky=sky[None], beam=beam[None], separate=False, lmax=lmax,\n"
        "    kmax=kmax, epsilon=eps, npoints=npoints, nthreads=0)\n"
        "print(rss() - before)\n")
    assert hp.Alm.getsize(lmax, kmax) == (kmax + 1) * (2 * lmax + 2 - kmax) // 2  # the sizes the code uses
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    grown = int(out.stdout.split()[-1])
    assert 0.95 * cube <= grown <= 1.05 * cube + 16 * 2**20, (grown, cube)


def test_accuracy_model_identities(small):
    _, _sky, p = small
    m = p.model
    for name in m.names:
        # nothing dropped -> no error
        assert m.rms(name, m.lmax_ref, m.kmax_ref) == 0.0
        assert m.estimate(name, m.lmax_ref, m.kmax_ref) == 0.0
        # errors never grow when more is kept; bound >= estimate >= rms (max of a map >= its rms)
        tab = m.rms_table(name)
        assert np.all(np.diff(tab, axis=1) <= 1e-15 * tab.max())
        L, K = 48, 2
        assert m.bound(name, L, K) >= m.estimate(name, L, K) >= m.rms(name, L, K) > 0
        # the proxy error map's rms over the sphere is the orientation-averaged rms (Parseval; the
        # HEALPix pixel mean of the squared map is a quadrature good to ~1e-5 here)
        pm = m.proxy_map(name, L, K)
        assert np.sqrt(np.mean(pm ** 2)) / (m.norm * m.peaks[name]) == pytest.approx(m.rms(name, L, K), rel=1e-4)


# The accuracy check: the default paper scan (all 180 x 180 samples, every ring crossing the
# Galactic plane) on the synthetic Galaxy at nside 64 (band limit 191).  The default sky (nside 128)
# passes the same checks (estimate / measured 1.45-1.66, measured on the development machine) but
# its plan and converged references take ~100 s there, mostly the far region's (383, 256) reference;
# at nside 64 the whole check is ~15 s.
ACCURACY = RunConfig(sky=SkyConfig(nside=64))


@pytest.fixture(scope="module")
def accuracy_case():
    regions = build_regions(ACCURACY.beam)
    sky = build_sky(ACCURACY.sky)
    p = plan(ACCURACY, target=1e-3, regions=regions, sky=sky)
    ptg = frames_to_euler(scan_from_config(ACCURACY.scan).beam_frames()).reshape(-1, 3)
    return regions, sky, p, ptg


def _measured_errors(sky, region, p, ptg, settings):
    """Max |G(L, K) - G_ref| / peak over the scan for each (L, K), G_ref converged (see below)."""
    m = p.model
    # reference at (lmax_ref, K_ref): the smallest K_ref whose rigorous Cauchy-Schwarz bound on the
    # dropped k > K_ref terms is <= target / 50, so the reference is good to 2 % of the target
    k_ref = min(p.kmax_ref, next(k for k in (8, 16, 32, 64, 128, 256)
                                 if k >= p.kmax_ref or m.bound(region.name, p.lmax_ref, k) <= p.target / 50))
    ref = HarmonicEngine(sky, [region], HarmonicSettings(p.lmax_ref, k_ref, 1e-8), norm=m.norm,
                         npoints=ptg.shape[0]).convolve_pointing(ptg)[region.name]
    peak = m.peaks[region.name]
    out = []
    for lmax, kmax, eps in settings:
        g = HarmonicEngine(sky, [region], HarmonicSettings(lmax, kmax, eps), norm=m.norm,
                           npoints=ptg.shape[0]).convolve_pointing(ptg)[region.name]
        out.append(float(np.max(np.abs(g - ref))) / peak)
    return out


def test_chosen_settings_meet_target_and_estimate_is_tight(accuracy_case):
    # The planner promises: each region's maximum error on the scan is <= target x its peak |G_r|,
    # with predicted = SAFETY (1.5) x estimate + epsilon, the estimate 1-2x the real maximum
    # (planner.accuracy).  Required here: measured <= target, estimate / measured in [1, 3], and
    # one step cheaper ((lmax - 1, kmax) or (lmax, kmax - 1), where the cost model makes it
    # cheaper) is predicted to miss the target: the choice is the cheapest the model allows.
    # Measured one step cheaper: 0.47-0.69 of the target in lmax, so still within it (the SAFETY
    # margin and the estimate's own, 1.5 x (1.1-2.0), by design), and 36x over it for the
    # intermediate region's kmax 1 -> 0.  At the chosen settings: estimate / measured = 1.73
    # (main), 1.42 (intermediate), 1.15 (far), measured 0.26-0.56 of the target.
    regions, sky, p, ptg = accuracy_case
    assert p.fits, p.reason
    m = p.model
    for region, row in zip(regions, p.rows):
        name, L, K = region.name, row.lmax, row.kmax
        assert row.predicted_error <= p.target

        def cost(lm, km, row=row):
            return sum(predict_times(lm, km, row.epsilon, p.n_samples, row.precision, p.n_samples, row.nthreads,
                                     p.rates))

        cheaper = [(lm, km) for lm, km in ((L - 1, K), (L, K - 1)) if km >= 0 and cost(lm, km) < cost(L, K)]
        assert cheaper, name
        errs = _measured_errors(sky, region, p, ptg, [(L, K, row.epsilon)] + [(lm, km, row.epsilon)
                                                                           for lm, km in cheaper])
        assert errs[0] <= p.target, (name, L, K, errs[0])
        assert 1.0 <= row.estimate / errs[0] <= 3.0, (name, L, K, row.estimate, errs[0])
        for (lm, km), err in zip(cheaper, errs[1:]):
            predicted = SAFETY * m.estimate(name, lm, km) + max(row.epsilon, PRECISION_FLOOR[row.precision])
            assert predicted > p.target, (name, lm, km, predicted)
            assert err >= errs[0] * (1 - 1e-6), (name, lm, km, err, errs[0])  # dropping more never helps here


def test_tiny_memory_limit_is_refused_naming_the_region(small):
    regions, sky, p = small
    tiny = plan(SMALL, target=1e-3, memory_limit_bytes=4096, regions=regions, sky=sky, model=p.model)
    assert not tiny.fits
    names = "|".join(r.name for r in regions)
    assert "the limit is 0.0 MiB" in tiny.reason
    with pytest.raises(PlanError, match=rf"region ({names}): lmax=\d+, kmax=\d+ needs [\d.]+ [GM]iB of "
                                        r"interpolator cube \(\+[\d.]+ [GM]iB a_lm\), the limit is"):
        check_fits(tiny)
    check_fits(p)  # the unconstrained plan fits


def test_unreachable_target_is_refused(small):
    regions, sky, p = small
    q = plan(SMALL, target=1e-5, precision="float32", epsilon=1e-5, regions=regions, sky=sky, model=p.model)
    assert not q.fits and "use precision float64" in q.reason
    with pytest.raises(PlanError, match="region main"):
        check_fits(q)


def test_format_plan_lists_every_region(small, capsys, monkeypatch):
    regions, _, p = small
    text = format_plan(p)
    for r in regions:
        assert text.count(f" {r.name} ") >= 2  # chosen and configured tables
    assert "fits: yes" in text and "--set engine.lmax=[" in text
    # plan_command prints the same table and returns 0 when it fits, 1 when not (its plan patched
    # where it looks it up, in gsc_harmonic.planner.report)
    from gsc_harmonic.planner import report
    monkeypatch.setattr(report, "plan", lambda cfg, **kw: p)
    assert plan_command(SMALL) == 0
    out, text = capsys.readouterr().out, format_plan(p)  # plus the run's whole memory before the verdict
    assert out.startswith(text.split("\nmemory: ")[0]) and out.endswith(text.splitlines()[-1] + "\n")
    assert "run memory (every array" in out
    monkeypatch.setattr(report, "plan", lambda cfg, **kw: __import__("dataclasses").replace(p, fits=False, reason="x"))
    assert plan_command(SMALL) == 1
    assert "fits: NO; x" in capsys.readouterr().out


def test_measure_rates_fits_a_usable_model():
    # Timings on a shared machine are noisy, so only the deterministic parts are asserted: the fitted
    # model is what predict_times evaluates, its coefficients are >= 0 (NNLS), and cost grows with size.
    table = []
    rates = measure_rates(sizes=[(32, 4, 1e-3), (64, 8, 1e-5), (96, 16, 1e-5), (64, 32, 1e-7)], n_samples=20_000,
                          nthreads=1, table=table)
    assert len(table) == 4 and rates.nthreads == 1 and rates.date
    coeffs = [rates.setup_s, rates.setup_s_per_sht, rates.setup_s_per_cube, rates.interp_s,
              rates.interp_s_per_kernel, rates.interp_s_per_log2cube]
    assert all(np.isfinite(c) and c >= 0 for c in coeffs) and rates.setup_s_per_sht + rates.setup_s_per_cube > 0
    for r in table:
        setup, interp = predict_times(r["lmax"], r["kmax"], r["epsilon"], 20_000, npoints=20_000, nthreads=1,
                                      rates=rates)
        assert setup == pytest.approx(r["setup_fit_s"], rel=1e-9)
        assert interp == pytest.approx(r["interp_fit_s_per_sample"] * 20_000, rel=1e-9)
    small_s = predict_times(64, 8, 1e-5, 10**6, npoints=10**6, nthreads=2)
    big_s = predict_times(383, 64, 1e-5, 10**6, npoints=10**6, nthreads=2)
    assert big_s[0] > 10 * small_s[0] and big_s[1] >= small_s[1] > 0


def test_mission_plan_counts_the_missions_pointings(small):
    # scan.preset = "planck": the plan's sample count (time and npoints hint) is every pointing the
    # interpolators will see, and the pilot peaks come from the mission's own circles
    from gsc_harmonic.config import apply_overrides
    from gsc_harmonic.pipeline.mission import mission_npoints, pilot_pointing
    from gsc_harmonic.planner import MISSION_RATES
    from gsc_harmonic.scan.from_config import scan_from_config

    regions, sky, _ = small
    base = ["scan.preset=planck", f"scan.mission_days={10 * 600 / 86400!r}", "scan.sample_rate_hz=1.0",
            "scan.pointing_period_s=600.0"]
    for reuse, per_det in (("false", 10 * 600), ("true", 10 * 60)):  # 60 samples per spin, 10 spins per period
        cfg = apply_overrides(SMALL, base + [f"mission.ring_set_reuse={reuse}"])
        scan = scan_from_config(cfg.scan)
        n_det = len(scan.detectors)  # the four default radiometers
        assert n_det == 4 and mission_npoints(scan, reuse == "true") == n_det * per_det
        p = plan(cfg, target=1e-3, regions=regions, sky=sky, pilot_samples=600)
        assert p.n_samples == n_det * per_det and p.rates is MISSION_RATES
    # pilot: whole circles (60 samples) of evenly spread periods, every detector
    ptg = pilot_pointing(scan, 600)
    assert ptg.shape == (n_det * 2 * 60, 3)
    np.testing.assert_array_equal(ptg[:60], scan.pointing(0, 60, scan.detectors[0]))
    np.testing.assert_array_equal(ptg[-60:], scan.pointing(9 * 600, 9 * 600 + 60, scan.detectors[-1]))


def test_calibration_pointing_comes_from_the_scan_samplers():
    # measure_rates times the package's own scans: whole rings of the paper preset (20 000 samples
    # each), or the start of the default planck-preset mission
    from gsc_harmonic.config import ScanConfig
    from gsc_harmonic.planner import calibration_pointing

    ptg = calibration_pointing(45_000)
    geom = scan_from_config(ScanConfig(n_spin=2, n_samples=20_000))
    np.testing.assert_array_equal(ptg, frames_to_euler(geom.beam_frames()).reshape(-1, 3))
    assert calibration_pointing(500).shape == (500, 3)
    mission = scan_from_config(ScanConfig(preset="planck"))
    np.testing.assert_array_equal(calibration_pointing(3000, "mission"),
                                  mission.pointing(0, 3000, mission.detectors[0]))
    with pytest.raises(ValueError, match="ordering must be 'rings' or 'mission'"):
        measure_rates(sizes=[(32, 4, 1e-3)], n_samples=100, ordering="random")


def test_cube_shape_follows_precision_and_default_npoints():
    # float32 has its own plan (ConvolverPlan_f: (60, 249, 496) at these settings, float64 (48, 201, 400));
    # npoints None is ducc0's default hint 1e9 ((76, 307, 614) here): all read off ducc0 itself
    tc = ducc0.totalconvolve
    for precision, cls in (("float64", tc.ConvolverPlan), ("float32", tc.ConvolverPlan_f)):
        for hint, npoints in ((10**6, 10**6), (None, 10**9)):
            p = cls(lmax=128, kmax=16, npoints=npoints, epsilon=1e-5, nthreads=1)
            assert cube_shape(128, 16, 1e-5, precision, hint, 1) == (p.Npsi(), p.Ntheta(), p.Nphi()), (precision, hint)
    assert cube_shape(128, 16, 1e-5, "float32", 10**6, 1) != cube_shape(128, 16, 1e-5, "float64", 10**6, 1)


@pytest.mark.parametrize("precision, item", [("float64", 8), ("float32", 4)])
def test_alm_bytes_by_hand(precision, item):
    # sky a_lm (L+1)(L+2)/2 and b_lk (K+1)(2L+2-K)/2 coefficients, each kept as complex128 (16 B) plus a
    # complex copy in the interpolator's precision (2 x item B): exact integers
    lmax, kmax = 100, 12
    n = (lmax + 1) * (lmax + 2) // 2 + (kmax + 1) * (2 * lmax + 2 - kmax) // 2
    assert predict_memory(lmax, kmax, 1e-4, precision, 10**6, 1)[1] == n * (16 + 2 * item)


def test_predict_times_is_the_linear_model_term_by_term():
    # One coefficient of Rates at a time (1 s per unit, measured with 2 threads), evaluated on 1 thread
    # (times x 2) for 1000 samples at (lmax, kmax) = (64, 8), epsilon 1e-5: kernel w = ceil(log10 1e5) + 1 = 6;
    # the features from ducc0's own plan; exact up to float rounding (1e-12).
    from gsc_harmonic.planner import Rates

    lmax, kmax, eps, n = 64, 8, 1e-5, 1000
    p = ducc0.totalconvolve.ConvolverPlan(lmax=lmax, kmax=kmax, npoints=n, epsilon=eps, nthreads=1)
    npsi, nth, nph = p.Npsi(), p.Ntheta(), p.Nphi()
    ncube = npsi * nth * nph

    def times(**coef):
        base = dict(setup_s=0.0, setup_s_per_sht=0.0, setup_s_per_cube=0.0, interp_s=0.0, interp_s_per_kernel=0.0,
                    interp_s_per_log2cube=0.0)
        return predict_times(lmax, kmax, eps, n, npoints=n, nthreads=1, rates=Rates(**{**base, **coef}, nthreads=2))

    assert times(setup_s=1.0) == pytest.approx((2.0, 0.0), rel=1e-12)
    assert times(setup_s_per_sht=1.0) == pytest.approx((2.0 * (kmax + 1) * (lmax + 1) ** 2 * nth, 0.0), rel=1e-12)
    assert times(setup_s_per_cube=1.0) == pytest.approx((2.0 * ncube, 0.0), rel=1e-12)
    assert times(interp_s=1.0) == pytest.approx((0.0, 2.0 * n), rel=1e-12)
    assert times(interp_s_per_kernel=1.0) == pytest.approx((0.0, 2.0 * n * 6 ** 3), rel=1e-12)
    # the cache term counts only cubes above 2^20 values: this one is below (0), a (255, 64) one above
    assert ncube < 2 ** 20 and times(interp_s_per_log2cube=1.0) == (0.0, 0.0)
    big = ducc0.totalconvolve.ConvolverPlan(lmax=255, kmax=64, npoints=n, epsilon=eps, nthreads=1)
    nbig = big.Npsi() * big.Ntheta() * big.Nphi()
    r = Rates(0.0, 0.0, 0.0, 0.0, 0.0, 1.0, nthreads=1)
    assert predict_times(255, 64, eps, n, npoints=n, nthreads=1, rates=r)[1] == pytest.approx(
        n * np.log2(nbig / 2 ** 20), rel=1e-12)


def _synthetic_model():
    """An AccuracyModel of a seeded sky (|a_lm| ~ 1/(1+l)) and a beam b_lk = exp(-l/2.5 - k), lmax_ref 20, kmax_ref 5."""
    from gsc_harmonic.planner.accuracy import AccuracyModel

    lref, kref = 20, 5
    rng = np.random.default_rng(3)
    ls, ms = hp.Alm.getlm(lref)
    sky = (rng.normal(size=ls.size) + 1j * rng.normal(size=ls.size)) / (1.0 + ls)
    sky[ms == 0] = sky[ms == 0].real
    lb, kb = hp.Alm.getlm(lref, np.arange(hp.Alm.getsize(lref, kref)))
    return AccuracyModel(sky, {"r": np.exp(-lb / 2.5 - kb) + 0j}, 1.0, {"r": 1.0}, lref, kref)


def test_predicted_error_is_safety_times_estimate_plus_interpolation_term():
    # planner.accuracy: predicted = 1.5 x estimate + max(epsilon, floor), floor 1e-12 (float64), 1e-4 (float32)
    from gsc_harmonic.planner.choice import _region_row
    from gsc_harmonic.planner.cost import DEFAULT_RATES

    m = _synthetic_model()
    est = m.estimate("r", 10, 2)
    assert est > 0
    for precision, eps, term in (("float64", 1e-6, 1e-6), ("float32", 1e-6, 1e-4), ("float32", 1e-3, 1e-3)):
        row = _region_row(m, "r", 10, 2, eps, precision, 1, 10**5, 10**5, DEFAULT_RATES)
        assert row.predicted_error == pytest.approx(1.5 * est + term, rel=1e-12, abs=0), (precision, eps)
        assert (row.estimate, row.rms, row.bound) == (est, m.rms("r", 10, 2), m.bound("r", 10, 2))


def test_choose_region_is_the_cheapest_that_meets_the_target():
    # Against a brute-force search of every (lmax <= 20, kmax <= min(lmax, 5)) on a synthetic model: the choice
    # meets the target (1.5 x estimate + epsilon <= target), neither one-step-cheaper neighbour does, and its
    # predicted time is the global minimum's to 1 % (the search is local: measured equal to it here, at
    # (13, 4); at a 3e-2 target it stops 0.3 % above the global minimum, at a setting two steps away).
    m = _synthetic_model()
    eps, n, target = 1e-6, 10**5, 3e-3

    def cost(lm, km):
        return sum(predict_times(lm, km, eps, n, "float64", n, 1))

    def meets(lm, km):
        return 1.5 * m.estimate("r", lm, km) + eps <= target

    L, K = choose_region(m, "r", target, epsilon=eps, nthreads=1, npoints=n, n_samples=n)
    assert meets(L, K)
    for lm, km in ((L - 1, K), (L, K - 1)):
        if lm >= 1 and km >= 0 and cost(lm, km) < cost(L, K):
            assert not meets(lm, km), (lm, km)
    best = min(cost(lm, km) for lm in range(1, 21) for km in range(min(lm, 5) + 1) if meets(lm, km))
    assert best <= cost(L, K) <= 1.01 * best, (L, K, cost(L, K), best)
    # a target no setting up to the reference reaches: None (the floor alone exceeds it)
    assert choose_region(m, "r", 1e-4, epsilon=1e-6, precision="float32", nthreads=1, npoints=n) is None


def test_estimate_is_the_largest_error_of_either_sign():
    # the error of a sample can be of either sign: the sky -> -sky flips the proxy map and leaves the
    # estimate (its largest |value|) unchanged; a peak twice as large halves every relative error
    from gsc_harmonic.planner.accuracy import AccuracyModel

    m = _synthetic_model()
    lref, kref = m.lmax_ref, m.kmax_ref
    lb, kb = hp.Alm.getlm(lref, np.arange(hp.Alm.getsize(lref, kref)))
    blm = {"r": np.exp(-lb / 2.5 - kb) + 0j}
    neg = AccuracyModel(-m.sky_alm, blm, 1.0, {"r": 1.0}, lref, kref)
    big = AccuracyModel(m.sky_alm, blm, 1.0, {"r": 2.0}, lref, kref)
    for L, K in ((6, 1), (10, 2), (14, 0)):
        pm = m.proxy_map("r", L, K)
        assert pm.max() != pytest.approx(-pm.min(), rel=1e-3)  # an asymmetric map: the sign matters here
        assert neg.estimate("r", L, K) == pytest.approx(m.estimate("r", L, K), rel=1e-12, abs=0)
        assert m.estimate("r", L, K) == pytest.approx(np.max(np.abs(pm)), rel=1e-12, abs=0)  # norm = peak = 1
        assert big.estimate("r", L, K) == pytest.approx(0.5 * m.estimate("r", L, K), rel=1e-12, abs=0)
        assert big.rms("r", L, K) == pytest.approx(0.5 * m.rms("r", L, K), rel=1e-12, abs=0)


def test_memory_problem_admits_rows_exactly_at_the_limit():
    # the interpolators may use the whole limit: 100 + 50 B fit in 150 B, not in 149 B (naming both regions)
    from types import SimpleNamespace

    from gsc_harmonic.planner.choice import _memory_problem

    rows = [SimpleNamespace(region=n, memory_bytes=b, cube_bytes=b, alm_bytes=0, lmax=8, kmax=2)
            for n, b in (("a", 100), ("b", 50))]
    assert _memory_problem(rows, 150, False, "float64") is None
    msg = _memory_problem(rows, 149, False, "float64")
    assert msg is not None and msg.startswith("regions a, b together need")


def test_paper_plan_counts_every_detectors_samples():
    # a paper-scan plan interpolates n_spin x n_samples pointings for each detector (one beam centre each)
    from gsc_harmonic.config import apply_overrides
    from gsc_harmonic.planner.choice import _scan_samples

    cfg = apply_overrides(SMALL, ["scan.n_spin=40", "scan.n_samples=50", 'scan.detector_names=["a","b"]',
                                  "scan.detector_psi_pol_deg=[0.0,45.0]"])
    assert _scan_samples(cfg, 100)[0] == 40 * 50 * 2


def test_memory_trade_takes_the_smaller_cubes_only_over_the_limit(monkeypatch):
    # _choose_rows: the time objective's rows, unless their cubes exceed the limit; then the memory objective's,
    # if those are smaller.  The synthetic model's two objectives agree, so a stand-in choose_region answers
    # (16, 5) for time and (9, 3) for memory, and the rows' bytes come from the real cost model
    from gsc_harmonic.planner import choice

    m = _synthetic_model()
    n = 10**5
    common = {"epsilon": 1e-6, "precision": "float64", "nthreads": 1, "npoints": n, "n_samples": n,
              "rates": choice.DEFAULT_RATES}
    row_args = (1e-6, "float64", 1, n, n, choice.DEFAULT_RATES)
    picks = {"time": (16, 5), "memory": (9, 3)}
    monkeypatch.setattr(choice, "choose_region", lambda model, name, target, objective="time", **kw: picks[objective])
    time_row = choice._region_row(m, "r", 16, 5, *row_args)
    mem_row = choice._region_row(m, "r", 9, 3, *row_args)
    assert mem_row.memory_bytes < time_row.memory_bytes

    def chosen(limit):
        rows, problems = choice._choose_rows(m, ["r"], 1e-2, limit, common, row_args)
        assert problems == []
        return rows[0].lmax, rows[0].kmax

    assert chosen(10 * time_row.memory_bytes) == (16, 5)       # within the limit: the fastest
    assert chosen(time_row.memory_bytes) == (16, 5)            # exactly at the limit: still within it
    assert chosen(time_row.memory_bytes - 1) == (9, 3)         # over it: the smaller cubes
    picks["memory"] = (20, 5)                                  # a memory choice that is no smaller: kept as is
    assert chosen(time_row.memory_bytes - 1) == (16, 5)


def test_pilot_peaks_are_the_largest_magnitude_of_a_negative_sky():
    # _pilot_peaks: peak |G_r| over the pilot pointings, whatever the sign; a sky of negative brightness
    # gives negative G everywhere, whose largest magnitude is -min(G), not max(G)
    from gsc_harmonic.beams.analytic import GaussianPattern
    from gsc_harmonic.beams.regions import split_regions
    from gsc_harmonic.planner.choice import _pilot_peaks
    from gsc_harmonic.sky.base import Sky

    lmax = 16
    ls, ms = hp.Alm.getlm(lmax)
    rng = np.random.default_rng(8)
    alm = 0.2 * (rng.normal(size=ls.size) + 1j * rng.normal(size=ls.size)) / (1.0 + ls) ** 2
    alm[ms == 0] = alm[ms == 0].real
    alm[0] = -10.0  # monopole -10 / sqrt(4 pi) K: a negative sky
    sky = Sky(alm=alm, name="negative")
    regions = split_regions([GaussianPattern(np.radians(10.0))] * 2, edges=np.radians([15.0]), names=("main", "far"))
    ptg = np.stack([np.arccos(rng.uniform(-1, 1, 300)), rng.uniform(0, 2 * np.pi, 300), rng.uniform(0, np.pi, 300)],
                   1)
    peaks = _pilot_peaks(sky, regions, ptg, 1.0, lmax, 1)
    ref = HarmonicEngine(sky, regions, HarmonicSettings(lmax=lmax, kmax=8, epsilon=1e-4, nthreads=1), norm=1.0,
                         npoints=300).convolve_pointing(ptg)
    for name, g in ref.items():
        assert np.all(g < 0) and peaks[name] > 0
        assert peaks[name] == pytest.approx(-np.min(g), rel=1e-12, abs=0)


@pytest.mark.parametrize("target", [0.2, 0.03])
def test_choose_region_reaches_kmax_equal_to_lmax(target):
    # a beam whose azimuthal power does not fall with k (b_lk = exp(-l)): at these targets the cheapest
    # setting that meets them keeps every k <= lmax, (2, 2) and (4, 4) (found by a brute-force search of every
    # (lmax <= 20, kmax <= min(lmax, 5)), as in test_choose_region_is_the_cheapest_that_meets_the_target).
    # The search's kmax cap at lmax (mutant planner:H13, lmax - 1) is made up for by the descent: this checks
    # the outcome, not the cap
    from gsc_harmonic.planner.accuracy import AccuracyModel

    m0 = _synthetic_model()
    lref, kref = m0.lmax_ref, m0.kmax_ref
    lb, kb = hp.Alm.getlm(lref, np.arange(hp.Alm.getsize(lref, kref)))
    m = AccuracyModel(m0.sky_alm, {"r": np.exp(-lb / 1.0) + 0j}, 1.0, {"r": 1.0}, lref, kref)
    eps, n = 1e-6, 10**5

    def cost(lm, km):
        return sum(predict_times(lm, km, eps, n, "float64", n, 1))

    def meets(lm, km):
        return 1.5 * m.estimate("r", lm, km) + eps <= target

    best = min((cost(lm, km), lm, km) for lm in range(1, lref + 1) for km in range(min(lm, kref) + 1)
               if meets(lm, km))
    assert best[1] == best[2]  # the case this test is for
    assert choose_region(m, "r", target, epsilon=eps, nthreads=1, npoints=n, n_samples=n) == (best[1], best[2])
