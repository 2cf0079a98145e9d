"""Co-addition of time-ordered data into maps (paper Sect. 2.4)."""
from __future__ import annotations

import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.maps.binning import RunningMaps, coadd, pixel_of_pointing


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(2001)


def test_coadd_hand_made_example():
    nside = 1  # 12 pixels
    pixels = np.array([[0, 0, 3], [3, 3, 11]])
    values = np.array([[1.0, 3.0, 10.0], [20.0, 30.0, -4.0]])
    maps, hits = coadd(pixels, values, nside)
    assert hits.dtype == np.int64 and hits.shape == (12,)
    expected_hits = np.zeros(12, np.int64)
    expected_hits[[0, 3, 11]] = [2, 3, 1]
    np.testing.assert_array_equal(hits, expected_hits)
    assert maps.dtype == np.float64 and maps.shape == (12,)
    assert maps[0] == 2.0 and maps[3] == 20.0 and maps[11] == -4.0
    unseen = np.setdiff1d(np.arange(12), [0, 3, 11])
    assert np.all(maps[unseen] == hp.UNSEEN)


def test_coadd_dict_of_regions():
    pixels = np.array([5, 5, 7])
    values = {"main": np.array([1.0, 2.0, 3.0]), "far": np.array([0.0, -2.0, 8.0])}
    maps, hits = coadd(pixels, values, 1)
    assert list(maps) == ["main", "far"]
    assert maps["main"][5] == 1.5 and maps["main"][7] == 3.0
    assert maps["far"][5] == -1.0 and maps["far"][7] == 8.0
    assert hits[5] == 2 and hits[7] == 1 and hits.sum() == 3
    assert np.all(maps["far"][hits == 0] == hp.UNSEEN)


def test_coadd_matches_loop(rng):
    nside = 4
    npix = hp.nside2npix(nside)
    pixels = rng.integers(0, npix, (30, 40))
    values = rng.normal(size=(30, 40))
    maps, hits = coadd(pixels, values, nside)
    for p in range(npix):
        sel = pixels == p
        assert hits[p] == sel.sum()
        if sel.any():
            assert maps[p] == pytest.approx(values[sel].mean(), rel=1e-12)
        else:
            assert maps[p] == hp.UNSEEN
    assert hits.sum() == pixels.size


def test_coadd_constant_signal_is_exact(rng):
    pixels = rng.integers(0, 48, 1000)
    maps, hits = coadd(pixels, np.full(1000, 1.25e-5), 2)
    np.testing.assert_allclose(maps[hits > 0], 1.25e-5, rtol=1e-14)


def test_coadd_validation():
    with pytest.raises(ValueError, match="integers"):
        coadd(np.array([0.0, 1.0]), np.array([1.0, 2.0]), 1)
    with pytest.raises(ValueError, match=r"\[0, 12\)"):
        coadd(np.array([0, 12]), np.array([1.0, 2.0]), 1)
    with pytest.raises(ValueError, match=r"\[0, 12\)"):
        coadd(np.array([-1]), np.array([1.0]), 1)
    with pytest.raises(ValueError, match="shape"):
        coadd(np.array([[0, 1]]), np.array([1.0, 2.0]), 1)
    with pytest.raises(ValueError, match="'far'.*shape"):
        coadd(np.array([0, 1]), {"main": [1.0, 2.0], "far": [1.0]}, 1)
    with pytest.raises(ValueError, match="non-finite"):
        coadd(np.array([0, 1]), np.array([1.0, np.nan]), 1)
    with pytest.raises(ValueError, match="power of 2"):
        coadd(np.array([0]), np.array([1.0]), 3)


def test_pixel_of_pointing(rng):
    nside = 32
    theta = rng.uniform(0, np.pi, (4, 7))
    phi = rng.uniform(0, 2 * np.pi, (4, 7))
    pix = pixel_of_pointing(theta, phi, nside)
    assert pix.dtype == np.int64 and pix.shape == (4, 7)
    np.testing.assert_array_equal(pix, hp.ang2pix(nside, theta, phi, nest=False))
    assert pixel_of_pointing(0.0, 0.0, nside) in range(4)  # north-pole ring (RING)
    with pytest.raises(ValueError, match=r"\[0, pi\]"):
        pixel_of_pointing(np.array([4.0]), np.array([0.0]), nside)
    with pytest.raises(ValueError, match="power of 2"):
        pixel_of_pointing(0.1, 0.1, 30)
    # a NaN longitude would be healpy's pixel -1 (silently); nside True is not the integer 1
    with pytest.raises(ValueError, match="finite"):
        pixel_of_pointing(np.array([0.5, 0.5]), np.array([0.0, np.nan]), nside)
    with pytest.raises(ValueError, match="power of 2"):
        coadd(np.array([0]), np.array([1.0]), True)


def test_pixel_of_pointing_accepts_both_poles():
    # theta in [0, pi] is closed at both ends: the poles are the first and last RING rings, 4 pixels each
    nside = 4
    npix = hp.nside2npix(nside)
    assert pixel_of_pointing(0.0, 1.0, nside) in range(4)
    south = pixel_of_pointing(np.array([np.pi, np.pi]), np.array([1.0, 4.0]), nside)
    assert np.all((south >= npix - 4) & (south < npix))
    np.testing.assert_array_equal(south, hp.ang2pix(nside, np.pi, np.array([1.0, 4.0])))
    with pytest.raises(ValueError, match=r"\[0, pi\]"):
        pixel_of_pointing(np.nextafter(np.pi, 4.0), 0.0, nside)


def test_running_maps_accumulate_chunks_like_one_sample_loop(rng):
    # chunks of any size, then one chunk whose samples stand for 3 spins summed (repeat) counted twice
    # (weight): the reference is a plain per-sample loop (np.add.at), sums / hits
    nside, names = 2, ["main", "far"]
    npix = hp.nside2npix(nside)
    running = RunningMaps(names, nside)
    ref_sums, ref_hits = np.zeros((2, npix)), np.zeros(npix, np.int64)
    for n, weight, repeat in ((50, 1, 1), (1, 1, 1), (120, 1, 1), (40, 2, 3)):
        pix = rng.integers(0, npix - 8, n)  # the last 8 pixels unobserved
        vals = {k: rng.normal(size=n) for k in names}
        running.add(pix, vals, weight=weight, repeat=repeat)
        for i, k in enumerate(names):
            np.add.at(ref_sums[i], pix, weight * vals[k])
        np.add.at(ref_hits, pix, weight * repeat)
    np.testing.assert_array_equal(running.hits, ref_hits)
    maps = running.maps()
    assert list(maps) == names
    seen = ref_hits > 0
    assert seen.sum() > 30 and not seen[-8:].any()
    for i, k in enumerate(names):
        # sums of <= ~10 O(1) terms in another order: 1e-13 is far above their round-off and far below
        # a lost chunk (an order-one change of the mean)
        np.testing.assert_allclose(maps[k][seen], ref_sums[i][seen] / ref_hits[seen], rtol=0, atol=1e-13)
        assert np.all(maps[k][~seen] == hp.UNSEEN)
