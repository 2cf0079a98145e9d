"""Polarized binning: I, Q, U from d = T + Q cos 2psi + U sin 2psi (docs/conventions.md)."""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.maps.binning import coadd
from gsc_harmonic.maps.pol_binning import (
    POL_RCOND_THRESHOLD, SUM_BLOCK, RunningPolMaps, bin_pol_streams, coadd_iqu, cos_sin_2psi, pixel_rcond,
    solve_iqu,
)

NSIDE = 8
NPIX = hp.nside2npix(NSIDE)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1010)


def _signal(t, q, u, pixels, psi):
    """The detector model, written here apart from the code under test."""
    return t[pixels] + q[pixels] * np.cos(2 * psi) + u[pixels] * np.sin(2 * psi)


def _rcond_reference(psi):
    """1 / cond of sum a a^T, a = (1, cos 2psi, sin 2psi), by numpy.linalg.cond."""
    a = np.stack([np.ones_like(psi), np.cos(2 * psi), np.sin(2 * psi)], 1)
    with np.errstate(divide="ignore"):
        return 1.0 / np.linalg.cond(a.T @ a)


def test_hand_made_three_angles():
    # psi = 0, pi/4, pi/2: d = T + Q, T + U, T - Q
    pixels = np.array([5, 5, 5])
    psi = np.array([0.0, np.pi / 4, np.pi / 2])
    maps, hits, rcond = coadd_iqu(pixels, psi, np.array([3.0, 4.0, -1.0]), 1)
    assert maps.shape == (3, 12) and hits[5] == 3
    np.testing.assert_allclose(maps[:, 5], [1.0, 2.0, 3.0], rtol=0, atol=1e-14)
    assert rcond[5] == pytest.approx(_rcond_reference(psi), rel=1e-12)
    others = np.arange(12) != 5
    assert np.all(maps[:, others] == hp.UNSEEN) and np.all(rcond[others] == 0)


def test_noiseless_iqu_recovered(rng):
    t, q, u = rng.normal(size=(3, NPIX)) * np.array([[1.0], [0.3], [0.3]])
    # 3 detectors (psi_pol 0, 45, 100 deg) x 4 crossings of random geometric psi per pixel, on 700 pixels
    seen = rng.permutation(NPIX)[:700]
    psi_geo = rng.uniform(-np.pi, np.pi, (seen.size, 4))
    psi_pol = np.radians([0.0, 45.0, 100.0])
    psi = (psi_geo[:, :, None] + psi_pol).ravel()
    pixels = np.repeat(seen, 12)
    order = rng.permutation(pixels.size)                      # samples in time order, not by pixel
    pixels, psi = pixels[order], psi[order]
    maps, hits, rcond = coadd_iqu(pixels, psi, _signal(t, q, u, pixels, psi), NSIDE)
    good = rcond >= POL_RCOND_THRESHOLD
    assert np.array_equal(np.flatnonzero(hits), np.sort(seen)) and np.all(hits[seen] == 12)
    assert good.sum() >= 690                                  # random angles: nearly all well conditioned
    np.testing.assert_allclose(maps[:, good], np.stack([t, q, u])[:, good], rtol=0, atol=1e-10)
    assert np.all(maps[:, ~good] == hp.UNSEEN)
    assert np.all(rcond <= 0.5 + 1e-15)


def test_uniform_angles_give_the_largest_rcond():
    psi = np.pi * np.arange(5) / 5
    _, _, rcond = coadd_iqu(np.zeros(5, int), psi, np.zeros(5), 1)
    assert rcond[0] == pytest.approx(0.5, rel=1e-12)


def test_too_few_angles_are_unseen_and_threshold_is_as_stated(rng):
    t, q, u = rng.normal(size=(3, NPIX))
    cases = {
        1: np.zeros(10),                                     # one angle, 10 hits
        2: np.tile([0.3, 1.1], 5),                            # two angles
        3: np.array([0.2, 0.2 + np.pi, 0.2 - np.pi, 0.2]),    # one angle modulo pi
        4: np.array([0.0, 0.7]),                              # two samples
    }
    # three angles 0, delta, 2 delta: rcond ~ delta^4 / 4 spans the threshold
    deltas = np.geomspace(1e-2, 1.0, 40)
    for i, d in enumerate(deltas):
        cases[10 + i] = np.array([0.0, d, 2 * d, 0.0, d, 2 * d])
    pixels = np.concatenate([np.full(a.size, p) for p, a in cases.items()])
    psi = np.concatenate(list(cases.values()))
    values = _signal(t, q, u, pixels, psi)
    expected = np.zeros(NPIX)
    for p, a in cases.items():
        expected[p] = _rcond_reference(a)
    for threshold in (POL_RCOND_THRESHOLD, 1e-2):
        maps, hits, rcond = coadd_iqu(pixels, psi, values, NSIDE, rcond_threshold=threshold)
        np.testing.assert_allclose(rcond, expected, rtol=1e-6, atol=1e-15)
        solved = np.all(maps != hp.UNSEEN, axis=0)
        assert np.array_equal(np.all(maps == hp.UNSEEN, axis=0), ~solved)   # I, Q, U together
        assert np.array_equal(solved, expected >= threshold)
        assert not solved[[1, 2, 3, 4]].any() and hits[1] == 10
        near = expected[10:]
        assert (near < threshold).any() and (near >= threshold).any()          # both sides occur
        assert np.all(hits[solved] >= 3)
        np.testing.assert_allclose(maps[:, solved], np.stack([t, q, u])[:, solved], rtol=0, atol=1e-9)
    # the default is the stated one
    default, _, _ = coadd_iqu(pixels, psi, values, NSIDE)
    assert np.array_equal(np.all(default != hp.UNSEEN, axis=0), expected >= 1e-3)


def _ring_set(rng, n_periods, spins, m):
    """A fold-able chunk: pixels and psi repeat every spin; the values do not."""
    pix = rng.integers(0, 40, (n_periods, 1, m)).repeat(spins, 1)
    psi = rng.uniform(-np.pi, np.pi, (n_periods, 1, m)).repeat(spins, 1)
    values = {"main": rng.normal(size=(n_periods, spins, m)), "far": rng.normal(size=(n_periods, spins, m))}
    return pix, psi, values


def test_chunked_fold_and_weight_equal_one_call(rng):
    spins, m, weight = 4, 300, 3
    chunks = [_ring_set(rng, n, spins, m) for n in (2, 1, 3)]
    running = RunningPolMaps(["main", "far"], NSIDE)
    with ThreadPoolExecutor(2) as pool:
        threaded = RunningPolMaps(["main", "far"], NSIDE)
        for pix, psi, values in chunks:
            fold = (pix.shape[0], spins, m)
            flat = {k: v.ravel() for k, v in values.items()}
            running.add(pix.ravel(), psi.ravel(), flat, fold=fold, weight=weight)
            threaded.add(pix.ravel(), psi.ravel(), flat, fold=fold, weight=weight, workers=pool)
    # one call on the expanded time line: every sample of every spin, repeated `weight` times
    pix = np.concatenate([c[0].ravel() for c in chunks]).repeat(weight)
    psi = np.concatenate([c[1].ravel() for c in chunks]).repeat(weight)
    values = {k: np.concatenate([c[2][k].ravel() for c in chunks]).repeat(weight) for k in ("main", "far")}
    ata, atd, hits = bin_pol_streams(pix, psi, [values["main"], values["far"]], NPIX)
    np.testing.assert_array_equal(running.hits, hits)
    np.testing.assert_allclose(running.ata, ata, rtol=1e-12, atol=1e-12 * np.abs(ata).max())
    np.testing.assert_allclose(running.atd, atd, rtol=1e-12, atol=1e-12 * np.abs(atd).max())
    for a in ("ata", "atd", "hits"):
        np.testing.assert_array_equal(getattr(threaded, a), getattr(running, a))
    ref, ref_hits, ref_rcond = coadd_iqu(pix, psi, values, NSIDE)
    maps = running.maps()
    assert list(maps) == ["main", "far"] and maps["main"].shape == (3, NPIX)
    np.testing.assert_array_equal(ref_hits, running.hits)
    np.testing.assert_allclose(running.rcond(), ref_rcond, rtol=1e-12, atol=1e-15)
    for k in maps:
        assert np.array_equal(maps[k] == hp.UNSEEN, ref[k] == hp.UNSEEN)
        seen = ref[k] != hp.UNSEEN
        assert seen[0].sum() >= 30
        np.testing.assert_allclose(maps[k][seen], ref[k][seen], rtol=0, atol=1e-12 * np.abs(ref[k][seen]).max())


def test_uniform_angles_give_the_intensity_mean(rng):
    pixels, psi = [], []
    for p, k in zip(range(0, 40, 4), (3, 4, 5, 7, 8, 3, 6, 9, 4, 5)):
        phase = rng.uniform(0, np.pi)
        angles = phase + np.pi * np.arange(k) / k + np.pi * rng.integers(-2, 3, k)  # 2psi uniform on the circle
        pixels.append(np.full(2 * k, p))                                            # each angle twice
        psi.append(np.tile(angles, 2))
    pixels, psi = np.concatenate(pixels), np.concatenate(psi)
    values = rng.normal(size=pixels.size)                        # any data, not only the model's
    maps, hits, rcond = coadd_iqu(pixels, psi, values, NSIDE)
    mean, mean_hits = coadd(pixels, values, NSIDE)
    seen = mean_hits > 0
    np.testing.assert_array_equal(hits, mean_hits)
    np.testing.assert_allclose(rcond[seen], 0.5, rtol=1e-12)
    np.testing.assert_allclose(maps[0, seen], mean[seen], rtol=0, atol=1e-12)
    assert np.all(maps[:, ~seen] == hp.UNSEEN)


def test_solve_iqu_and_rcond_shapes():
    ata = np.zeros((6, 12))
    assert np.all(pixel_rcond(ata) == 0)
    iqu, rcond = solve_iqu(ata, np.zeros((2, 3, 12)))
    assert iqu.shape == (2, 3, 12) and np.all(iqu == hp.UNSEEN) and np.all(rcond == 0)
    with pytest.raises(ValueError, match="ata must have shape"):
        solve_iqu(ata, np.zeros((2, 12)))


def test_validation():
    pix = np.array([0, 1, 1])
    psi = np.array([0.0, 0.5, 1.0])
    v = np.ones(3)
    with pytest.raises(ValueError, match="pixels must be integers"):
        coadd_iqu(pix.astype(float), psi, v, 1)
    with pytest.raises(ValueError, match=r"pixel indices must lie in \[0, 12\) for nside 1, got \[0, 12\]"):
        coadd_iqu(np.array([0, 12, 1]), psi, v, 1)
    with pytest.raises(ValueError, match=r"pixel indices must lie in \[0, 12\)"):
        coadd_iqu(np.array([-1, 0, 1]), psi, v, 1)
    with pytest.raises(ValueError, match=r"psi has shape \(2,\), pixels have \(3,\)"):
        coadd_iqu(pix, psi[:2], v, 1)
    with pytest.raises(ValueError, match="psi contains 1 non-finite angles"):
        coadd_iqu(pix, np.array([0.0, np.nan, 1.0]), v, 1)
    with pytest.raises(ValueError, match=r"values have shape \(2,\), pixels have \(3,\)"):
        coadd_iqu(pix, psi, v[:2], 1)
    with pytest.raises(ValueError, match="values contain 1 non-finite samples"):
        coadd_iqu(pix, psi, np.array([1.0, np.inf, 2.0]), 1)
    with pytest.raises(ValueError, match=r"values\['far'\] contain 1 non-finite"):
        coadd_iqu(pix, psi, {"main": v, "far": np.array([np.nan, 1.0, 1.0])}, 1)
    with pytest.raises(ValueError, match="nside must be a power of 2"):
        coadd_iqu(pix, psi, v, 3)
    for bad in (0.0, -1e-3, 0.6, np.nan):
        with pytest.raises(ValueError, match=r"rcond_threshold must lie in \(0, 0.5\]"):
            coadd_iqu(pix, psi, v, 1, rcond_threshold=bad)
    with pytest.raises(ValueError, match="rcond_threshold"):
        RunningPolMaps(["a"], 1, rcond_threshold=1.0)
    with pytest.raises(ValueError, match="nside must be a power of 2"):
        RunningPolMaps(["a"], 5)


def test_cos_sin_2psi_against_numpy(rng):
    # random angles over several turns, and the angles where tan is 0, +-1 or near its poles
    special = np.array([0.0, np.pi / 4, -np.pi / 4, np.pi / 2, -np.pi / 2, np.pi, -np.pi, 3 * np.pi / 2,
                        np.nextafter(np.pi / 2, 0), np.nextafter(np.pi / 2, 4), 1e-300, -7.5])
    psi = np.concatenate([rng.uniform(-4 * np.pi, 4 * np.pi, 200_000), special])
    c, s = cos_sin_2psi(psi)
    # a few ulp of 1: t = tan psi to ~1 ulp, and c, s change by at most |dt| / t-scale (their
    # derivatives in t times t are <= 1); 1e-15 is ~4.5 ulp, a sign or factor-2 slip is ~1
    np.testing.assert_allclose(c, np.cos(2 * psi), rtol=0, atol=1e-15)
    np.testing.assert_allclose(s, np.sin(2 * psi), rtol=0, atol=1e-15)
    assert np.all(np.isfinite(c)) and np.all(np.isfinite(s))


@pytest.mark.parametrize("npix, m", [(48, int(2.25 * SUM_BLOCK)),   # 4.5 blocks: the lanes, a partial block
                                     (49152, 50_000)])               # one block of 4 npix: whole-array rows
def test_blocked_sums_equal_a_sample_by_sample_sum(rng, npix, m):
    # folded (2 periods x 2 spins x m) and weighted
    spins, weight = 2, 3
    pix = np.repeat(rng.integers(0, npix, (2, 1, m)), spins, 1)
    psi = np.repeat(rng.uniform(-np.pi, np.pi, (2, 1, m)), spins, 1)
    streams = [rng.normal(size=(2, spins, m)) for _ in range(2)]
    fold = (2, spins, m)
    ata, atd, hits = bin_pol_streams(pix.ravel(), psi.ravel(), [v.ravel() for v in streams], npix,
                                     weight=weight, fold=fold)
    with ThreadPoolExecutor(2) as pool:
        threaded = bin_pol_streams(pix.ravel(), psi.ravel(), [v.ravel() for v in streams], npix,
                                   weight=weight, fold=fold, workers=pool)
    for a, b in zip((ata, atd, hits), threaded):  # the lanes do not depend on the threads
        np.testing.assert_array_equal(a, b)
    # the reference: every sample of every spin, numpy's cos and sin, np.add.at, weight times
    p, q = pix.ravel(), 2 * psi.ravel()
    a_k = np.stack([np.ones_like(q), np.cos(q), np.sin(q)])
    ref_ata = np.zeros((6, npix))
    for row, (i, j) in enumerate(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))):
        np.add.at(ref_ata[row], p, weight * a_k[i] * a_k[j])
    ref_atd = np.zeros((2, 3, npix))
    for k, v in enumerate(streams):
        for row in range(3):
            np.add.at(ref_atd[k, row], p, weight * v.ravel() * a_k[row])
    np.testing.assert_array_equal(hits, np.bincount(p, minlength=npix) * weight)
    # sums of <= ~ 2e4 terms of size <= 3 in another order: 1e-12 of the largest sum is far above
    # their round-off (~1e-14) and far below a dropped block (~1/9 of every sum) or a swapped c, s
    np.testing.assert_allclose(ata, ref_ata, rtol=0, atol=1e-12 * np.abs(ref_ata).max())
    np.testing.assert_allclose(atd, ref_atd, rtol=0, atol=1e-12 * np.abs(ref_atd).max())


def test_threshold_one_half_is_allowed_and_solves_ideal_pixels():
    # rcond <= 1/2 always, = 1/2 for uniformly spread 2 psi: psi = 0, pi/4, pi/2, 3 pi/4 give sum a a^T =
    # diag(4, 2, 2) exactly (written here by hand), rcond = 2/4.  "Solved iff rcond >= threshold" and the
    # threshold's range (0, 1/2] must then solve it at 1/2; diag(4, 2, 1.5) (rcond 3/8) stays UNSEEN.
    t, q, u = 1.5, -0.25, 0.75
    ata = np.array([[4.0, 0.0, 0.0, 2.0, 0.0, 2.0], [4.0, 0.0, 0.0, 2.0, 0.0, 1.5]]).T
    atd = np.array([[4 * t, 2 * q, 2 * u], [4 * t, 2 * q, 1.5 * u]]).T[None]   # sum d, sum d c, sum d s
    iqu, rcond = solve_iqu(ata, atd, rcond_threshold=0.5)
    assert rcond[0] == 0.5 and rcond[1] == pytest.approx(0.375, rel=1e-14)
    np.testing.assert_allclose(iqu[0, :, 0], [t, q, u], rtol=0, atol=1e-15)  # a diagonal solve: exact
    assert np.all(iqu[0, :, 1] == hp.UNSEEN)
    running = RunningPolMaps(["a"], 1, rcond_threshold=0.5)
    assert running.rcond_threshold == 0.5


def test_running_pol_maps_use_their_own_threshold(rng):
    # three angles 0, delta, 2 delta (rcond ~ delta^4 / 4) on 40 pixels straddling 1e-2 and the default
    # 1e-3; added in two chunks, RunningPolMaps(rcond_threshold=1e-2) must solve exactly the pixels whose
    # rcond (numpy.linalg.cond of the hand-built matrix) is >= 1e-2, with the model's T, Q, U
    t, q, u = rng.normal(size=(3, NPIX))
    deltas = np.geomspace(0.1, 1.0, 40)
    angles = [np.array([0.0, d, 2 * d, 0.0, d, 2 * d]) for d in deltas]
    pixels = np.concatenate([np.full(6, p) for p in range(40)])
    psi = np.concatenate(angles)
    values = _signal(t, q, u, pixels, psi)
    expected = np.array([_rcond_reference(a) for a in angles])
    assert ((expected >= 1e-3) & (expected < 1e-2)).sum() >= 5 and (expected >= 1e-2).sum() >= 5
    running = RunningPolMaps(["main"], NSIDE, rcond_threshold=1e-2)
    half = pixels.size // 2 + 1
    running.add(pixels[:half], psi[:half], {"main": values[:half]})
    running.add(pixels[half:], psi[half:], {"main": values[half:]})
    iqu = running.maps()["main"]
    solved = np.all(iqu != hp.UNSEEN, axis=0)
    np.testing.assert_array_equal(solved[:40], expected >= 1e-2)
    assert not solved[40:].any()
    # the solve amplifies rounding by <= 1/sqrt(rcond) <= 10 here: 1e-12 is far above it, far below O(1)
    np.testing.assert_allclose(iqu[:, solved], np.stack([t, q, u])[:, solved], rtol=0, atol=1e-12)
