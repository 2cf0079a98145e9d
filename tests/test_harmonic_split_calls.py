"""HarmonicEngine's split calls (``split_threads``), against ducc0's own one-call interpolation.

ducc0 interpolates each point on its own (the kernel's support around it in the data cube), so a point's
value does not depend on which call, or which piece of a call, it is in.  With ``split_threads`` = n the
interpolators are built with one thread and each call is cut into n pieces run concurrently: the values
must then equal, bit for bit, those of an engine built with one thread that interpolates everything in one
call (``split_threads`` = 0, ``nthreads`` = 1), for every n, every region and any ``chunk``.
"""
import numpy as np
import pytest

from gsc_harmonic.beams.analytic import GaussianPattern
from gsc_harmonic.beams.regions import split_regions
from gsc_harmonic.config import RunConfig, apply_overrides
from gsc_harmonic.convolve.harmonic import HarmonicEngine, HarmonicSettings
from gsc_harmonic.pipeline.mission.run import interpolator_threads, mission_identity, split_threads
from gsc_harmonic.scan.from_config import scan_from_config
from gsc_harmonic.sky.random import bandlimited_sky

DEG = np.pi / 180.0
N = 5003  # prime: pieces of unequal length, and no piece boundary on a chunk boundary


@pytest.fixture(scope="module")
def inputs():
    rng = np.random.default_rng(2718)
    lmax = 32
    sky = bandlimited_sky(lmax, rng, spectrum=lambda ell: 1.0 / (ell + 1.0) ** 2, amplitude_K=1e-3)
    # a broad beam: every region holds power
    regions = split_regions(GaussianPattern(40 * DEG), [15 * DEG, 50 * DEG], ["main", "near", "far"])
    ptg = np.stack([rng.uniform(0.0, np.pi, N), rng.uniform(0.0, 2 * np.pi, N), rng.uniform(-np.pi, np.pi, N)], -1)
    return sky, regions, ptg


def _engine(inputs, nthreads, split, chunk=4_000_000):
    sky, regions, _ = inputs
    st = HarmonicSettings(lmax=32, kmax=6, epsilon=1e-7, nthreads=nthreads)
    return HarmonicEngine(sky, regions, st, norm=1.0, chunk=chunk, split_threads=split)


@pytest.fixture(scope="module")
def reference(inputs):
    """One call per region, interpolators built with one thread."""
    return _engine(inputs, 1, 0).convolve_pointing(inputs[2])


@pytest.mark.parametrize("split, chunk", [(1, 4_000_000), (2, 4_000_000), (3, 4_000_000), (2, 1200), (5, 997)])
def test_split_calls_give_the_one_call_values_bit_for_bit(inputs, reference, split, chunk):
    # the settings ask for 2 threads: a split engine must still build its interpolators with one
    eng = _engine(inputs, 2, split, chunk)
    got = eng.convolve_pointing(inputs[2])
    assert set(got) == set(reference)
    for name, ref in reference.items():
        assert np.array_equal(got[name], ref), name
    assert all(eng.timings[f"{r}/interpol_s"] > 0 for r in reference)


def test_a_multithreaded_build_differs_only_in_the_last_bits(inputs, reference):
    # why the identity records the build's threads: ducc0's set-up with 2 threads sums in another order.
    # Relative to each region's peak the values agree to 1e-13 (measured ~1e-16)
    got = _engine(inputs, 2, 0).convolve_pointing(inputs[2])
    for name, ref in reference.items():
        np.testing.assert_allclose(got[name], ref, rtol=0, atol=1e-13 * np.abs(ref).max())


def test_pieces_cover_every_sample_once_within_the_chunk(inputs):
    for split, chunk, n in [(2, 4_000_000, 5003), (3, 1200, 5003), (4, 10, 7), (2, 100, 1), (8, 3, 3)]:
        eng = _engine(inputs, 1, split, chunk)
        pieces = eng._pieces(n)
        assert pieces[0][0] == 0 and pieces[-1][1] == n
        assert all(b0 == a1 for (_, b0), (a1, _) in zip(pieces[:-1], pieces[1:]))
        assert all(0 < b - a <= chunk for a, b in pieces)
        calls = -(-n // chunk)
        assert len(pieces) == calls * max(1, min(split, n // calls))


@pytest.mark.parametrize("bad", [-1, 1.5, True, "2"])
def test_a_bad_split_is_refused_by_name(inputs, bad):
    with pytest.raises((ValueError, TypeError), match="split_threads"):
        _engine(inputs, 1, bad)


# the smallest planck-preset missions: one whose phases repeat (ring sets), the same as a time line
SMALL = ("scan.preset=planck", "scan.sample_rate_hz=1.0", "scan.pointing_period_s=600.0",
         f"scan.mission_days={2 * 600 / 86400!r}", "beam.pattern=schematic", "engine.nthreads=2")


def test_a_time_line_mission_splits_its_calls_and_records_one_build_thread():
    rings = apply_overrides(RunConfig(), [*SMALL, "mission.ring_set_reuse=true"])
    line = apply_overrides(RunConfig(), [*SMALL, "mission.ring_set_reuse=false"])
    assert scan_from_config(rings.scan).phases_repeat
    assert split_threads(rings, scan_from_config(rings.scan)) == 0
    assert interpolator_threads(rings) == 2 and mission_identity(rings)["threads"] == 2
    assert split_threads(line, scan_from_config(line.scan)) == 2
    assert interpolator_threads(line) == 1 and mission_identity(line)["threads"] == 1
    # the values do not depend on the pieces: another engine.nthreads resumes the same time line
    other = apply_overrides(line, ["engine.nthreads=3"])
    assert split_threads(other, scan_from_config(other.scan)) == 3 and mission_identity(other)["threads"] == 1
