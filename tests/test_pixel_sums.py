"""The compiled per-pixel sums and stream statistics (maps.pixel_sums) against numpy's bincount and reductions."""
import numpy as np
import pytest

from gsc_harmonic.maps.binning import bin_streams
from gsc_harmonic.maps.pixel_sums import add_streams_at_pixels, fold_with_stats, value_stats
from gsc_harmonic.pipeline.mission.binning import stream_stats


@pytest.fixture
def stream():
    rng = np.random.default_rng(11)
    n, npix = 100_003, 3072
    # pixels along a scan: runs of neighbours, every pixel hit many times, so the order of the sums matters
    pix = ((np.cumsum(rng.integers(0, 3, n)) * 7) % npix).astype(np.int64)
    return pix, rng.normal(size=n) * np.exp(rng.uniform(-5, 5, n)), npix


def test_sums_are_bincounts_bit_for_bit(stream):
    pix, v, npix = stream
    out, hits = np.zeros((1, npix)), np.zeros(npix, dtype=np.int64)
    add_streams_at_pixels(pix, [v], out, hits)
    # the same order of additions (sample after sample from zero): the same bits, not merely close
    np.testing.assert_array_equal(out[0], np.bincount(pix, weights=v, minlength=npix))
    np.testing.assert_array_equal(hits, np.bincount(pix, minlength=npix))
    # float32 values are summed in float64, as bincount casts its weights; a strided view is read as it is
    out32 = np.zeros((2, npix))
    add_streams_at_pixels(pix[::2], [v[::2].astype(np.float32), v[::2]], out32, np.zeros(npix, dtype=np.int64))
    np.testing.assert_array_equal(out32[0], np.bincount(pix[::2], weights=v[::2].astype(np.float32), minlength=npix))
    np.testing.assert_array_equal(out32[1], np.bincount(pix[::2], weights=v[::2], minlength=npix))


def test_streams_in_one_pass_are_bincounts_bit_for_bit(stream):
    pix, v, npix = stream
    streams = [v, v[::-1].copy(), 3.0 * v]
    sums, hits = np.full((3, npix), 0.0), np.zeros(npix, dtype=np.int64)
    add_streams_at_pixels(pix, streams, sums, hits)
    for r, x in enumerate(streams):
        np.testing.assert_array_equal(sums[r], np.bincount(pix, weights=x, minlength=npix))
    np.testing.assert_array_equal(hits, np.bincount(pix, minlength=npix))
    # streams of different dtypes are summed in float64 alike
    mixed, h2 = np.zeros((2, npix)), np.zeros(npix, dtype=np.int64)
    add_streams_at_pixels(pix, [v, v.astype(np.float32)], mixed, h2)
    np.testing.assert_array_equal(mixed[1], np.bincount(pix, weights=v.astype(np.float32), minlength=npix))
    # no stream: the hits alone
    h3 = np.zeros(npix, dtype=np.int64)
    add_streams_at_pixels(pix, [], np.zeros((0, npix)), h3)
    np.testing.assert_array_equal(h3, hits)


def test_bin_streams_weight_fold_and_threads_keep_the_bits(stream):
    from concurrent.futures import ThreadPoolExecutor

    pix, v, npix = stream
    n = 3 * 5 * 6000  # three periods of five spins of 6000 samples
    pix, v = np.tile(pix[:6000], 15), v[:n]
    fold = (3, 5, 6000)
    with ThreadPoolExecutor(2) as pool:
        sums, hits = bin_streams(pix, [v, 2.0 * v], npix, weight=4, fold=fold, workers=pool)
    folded = v.reshape(fold).sum(1).ravel()
    bins = pix.reshape(fold)[:, 0, :].ravel()
    np.testing.assert_array_equal(sums[0], 4 * np.bincount(bins, weights=folded, minlength=npix))
    np.testing.assert_array_equal(sums[1], 4 * np.bincount(bins, weights=2.0 * folded, minlength=npix))
    np.testing.assert_array_equal(hits, 4 * 5 * np.bincount(bins, minlength=npix))


@pytest.mark.parametrize("bad", [-1, 3072])
def test_pixels_outside_the_map_are_refused_by_name(stream, bad):
    pix, v, npix = stream
    pix = pix.copy()
    pix[777] = bad
    with pytest.raises(ValueError, match=f"pixel index {bad} at sample 777 is outside \\[0, {npix}\\)"):
        add_streams_at_pixels(pix, [v], np.zeros((1, npix)), np.zeros(npix, dtype=np.int64))
    with pytest.raises(ValueError, match="at sample 777"):
        add_streams_at_pixels(pix, [], np.zeros((0, npix)), np.zeros(npix, dtype=np.int64))
    with pytest.raises(ValueError, match="at sample 777"):
        add_streams_at_pixels(pix, [v, v], np.zeros((2, npix)), np.zeros(npix, dtype=np.int64))
    with pytest.raises(ValueError, match="at sample 777"):
        bin_streams(pix, [v], npix)
    pix[0] = bad  # the very first sample (no run open yet; -1 is not "the open run")
    with pytest.raises(ValueError, match=f"pixel index {bad} at sample 0 is outside"):
        add_streams_at_pixels(pix, [v], np.zeros((1, npix)), np.zeros(npix, dtype=np.int64))


@pytest.mark.parametrize("n", [0, 1, 3, 4, 5, 100_003])
def test_stats_are_numpys_reductions(stream, n):
    _, v, _ = stream
    g = v[:n]
    st = value_stats(g)
    if n == 0:
        assert st[0] == np.inf and st[1] == -np.inf and st[2] == 0.0 and st[3] == 0.0
        return
    assert st[0] == g.min() and st[1] == g.max()
    # four partial sums against numpy's pairwise ones: both within n ulp of the sum of |g| (a bound for
    # any order of additions); the values span e^+-5, so a dropped partial sum would miss by far more
    scale = np.finfo(float).eps * n
    assert abs(st[2] - np.sum(g)) <= scale * np.sum(np.abs(g))
    assert abs(st[3] - np.sum(g * g)) <= scale * np.sum(g * g)


def test_stats_say_nan():
    g = np.arange(10.0)
    g[6] = np.nan
    assert np.all(np.isnan(value_stats(g)))


def test_stream_stats_weights_and_fold():
    rng = np.random.default_rng(2)
    g = rng.normal(size=(2, 3, 50))
    folded, (lo, hi, total, squares) = stream_stats(g.ravel(), g.shape, weight=7)
    np.testing.assert_array_equal(folded, g.sum(1).ravel())
    assert lo == g.min() and hi == g.max()
    np.testing.assert_allclose([total, squares], [7 * g.sum(), 7 * np.sum(g * g)], rtol=1e-13)
    # without a fold the stream is its own fold, and the sum its own
    same, st = stream_stats(g.ravel(), None)
    assert np.shares_memory(same, g)
    assert st[2] == pytest.approx(g.sum(), rel=1e-13) and st[3] == pytest.approx(np.sum(g * g), rel=1e-13)


@pytest.mark.parametrize("fold", [(1, 1, 1), (3, 1, 7), (2, 60, 1950), (4, 5, 8), (3, 7, 9), (1, 2, 3), (0, 4, 5)])
def test_fold_with_stats_is_numpys_fold(fold):
    """The fold is numpy's own sum over the spins, bit for bit; the statistics are numpy's reductions'.

    m = 1950 is the paper's spin (2 mod 4), 8 and 9 put the spins' rows on and off the four partial
    sums' boundaries, 3 is shorter than one group of four, 0 periods is an empty chunk."""
    rng = np.random.default_rng(sum(fold))
    g = np.exp(rng.uniform(-5, 5, size=fold)) * rng.choice([-1.0, 1.0], size=fold)
    folded, st = fold_with_stats(g.ravel(), fold)
    assert folded.shape == (fold[0] * fold[2],)
    np.testing.assert_array_equal(folded, g.sum(1).ravel())
    if g.size == 0:
        assert st[0] == np.inf and st[1] == -np.inf and st[2] == 0.0 and st[3] == 0.0
        return
    assert st[0] == g.min() and st[1] == g.max()
    # four partial sums against numpy's pairwise ones: both within n ulp of the sum of |g| (a bound for any
    # order of additions); the values span e^+-5, so a dropped or doubled spin or sample misses by far more
    scale = np.finfo(float).eps * g.size
    assert abs(st[2] - np.sum(g)) <= scale * np.sum(np.abs(g))
    assert abs(st[3] - np.sum(g * g)) <= scale * np.sum(g * g)


def test_fold_with_stats_says_nan_and_refuses_a_wrong_fold():
    g = np.arange(24.0)
    g[17] = np.nan
    folded, st = fold_with_stats(g, (2, 3, 4))
    assert np.all(np.isnan(st)) and np.isnan(folded[5]) and np.isfinite(folded[4])
    h = np.zeros(8)
    h[1], h[6] = np.inf, -np.inf  # inf - inf: no sum, so no min or max either; the squares are inf
    np.testing.assert_array_equal(fold_with_stats(h, (1, 2, 4))[1], [np.nan, np.nan, np.nan, np.inf])
    with pytest.raises(ValueError, match=r"shape \(24,\) does not fold as \(2, 4, 4\)"):
        fold_with_stats(np.zeros(24), (2, 4, 4))


@pytest.mark.parametrize("what", ["sums_columns", "sums_rows", "short_stream", "hits_2d"])
def test_mismatched_shapes_are_refused_before_any_addition(stream, what):
    # the compiled pass indexes sums, hits and the streams unchecked: a wrong shape must be refused by name,
    # not read or written past an array's end, and nothing is added
    pix, v, npix = stream
    sums, hits, streams = np.zeros((2, npix)), np.zeros(npix, dtype=np.int64), [v, 2.0 * v]
    if what == "sums_columns":
        sums = np.zeros((2, npix // 2))
    elif what == "sums_rows":
        sums = np.zeros((1, npix))
    elif what == "short_stream":
        streams = [v, v[:-1]]
    else:
        hits = np.zeros((1, npix), dtype=np.int64)
    with pytest.raises(ValueError, match="add_streams_at_pixels: .*(sums has shape|must be 1-D)"):
        add_streams_at_pixels(pix, streams, sums, hits)
    assert not sums.any() and not hits.any()


def test_runs_of_a_pixel_and_revisits_keep_bincounts_bits():
    # long runs in one pixel (a slow scan at low nside), pixels revisited after others, a run at the very
    # end, single samples: each run is summed in registers from the pixel's sum so far
    rng = np.random.default_rng(4)
    npix = 48
    lengths = rng.integers(1, 40, 400)
    pix = np.repeat(rng.integers(0, npix, lengths.size), lengths).astype(np.int64)
    streams = [np.exp(rng.uniform(-5, 5, pix.size)) * rng.choice([-1.0, 1.0], pix.size) for _ in range(3)]
    sums, hits = np.full((3, npix), 0.0), np.zeros(npix, dtype=np.int64)
    add_streams_at_pixels(pix, streams, sums, hits)
    for r, x in enumerate(streams):
        np.testing.assert_array_equal(sums[r], np.bincount(pix, weights=x, minlength=npix))
    np.testing.assert_array_equal(hits, np.bincount(pix, minlength=npix))
    # sums that do not start at zero: the run's first addition is to what the pixel already held
    again = sums.copy()
    add_streams_at_pixels(pix[:500], [x[:500] for x in streams], again, hits.copy())
    for r, x in enumerate(streams):
        want = sums[r].copy()
        for p, v in zip(pix[:500], x[:500]):
            want[p] += v
        np.testing.assert_array_equal(again[r], want)


def test_a_bad_pixel_inside_a_run_leaves_the_samples_before_it(stream):
    pix, v, npix = stream
    pix = np.repeat(pix[:3000], 4)  # runs of four
    v = v[:pix.size]
    bad = 4 * 500 + 2  # in the middle of a run
    pix[bad] = npix
    sums, hits = np.zeros((2, npix)), np.zeros(npix, dtype=np.int64)
    with pytest.raises(ValueError, match=f"pixel index {npix} at sample {bad} is outside"):
        add_streams_at_pixels(pix, [v, 2.0 * v], sums, hits)
    np.testing.assert_array_equal(sums[1], np.bincount(pix[:bad], weights=2.0 * v[:bad], minlength=npix))
    np.testing.assert_array_equal(hits, np.bincount(pix[:bad], minlength=npix))
