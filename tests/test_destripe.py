"""Destriping with one offset per scan circle (paper Sect. 5.1; Maino et al. 1999)."""
from __future__ import annotations

import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.systematics.destriper import destripe
from gsc_harmonic.maps.binning import coadd
from gsc_harmonic.systematics.noise import PAPER_ERA, RadiometerNoise, circle_noise
from gsc_harmonic.scan.paper import ScanGeometry

NSIDE = 16


def _scan_pixels(geom: ScanGeometry, nside: int) -> np.ndarray:
    """RING pixel of the beam centre (z_bf, galactic) of every sample."""
    z = geom.beam_frames(coord="G")[..., 2, :]
    return hp.vec2pix(nside, z[..., 0], z[..., 1], z[..., 2]).astype(np.int64)


@pytest.fixture(scope="module")
def paper_scan() -> tuple[ScanGeometry, np.ndarray]:
    """The paper's scan (alpha = 80 deg, beam at 5.62 deg), 180 rings x 180 samples, 1 h dwell."""
    geom = ScanGeometry(n_spin=180, n_samples=180, mission_duration=180 * 3600.0)
    return geom, _scan_pixels(geom, NSIDE)


def _cl(m: np.ndarray, hits: np.ndarray) -> np.ndarray:
    """C_l of a map with unobserved pixels set to zero and the observed mean removed."""
    seen = hits > 0
    x = np.where(seen, m, 0.0)
    x[seen] -= x[seen].mean()
    return hp.anafast(x, lmax=3 * NSIDE - 1)


def test_noiseless_offsets_recovered_exactly(paper_scan, rng):
    _, pix = paper_scan
    sky = 1e-3 * rng.standard_normal(hp.nside2npix(NSIDE))
    offsets = 1e-2 * rng.standard_normal(pix.shape[0])
    tod = offsets[:, None] + sky[pix]
    res = destripe(tod, pix, NSIDE, tol=1e-13)
    assert res.converged and res.n_components == 1
    # Fixed overall offset: sum a_i = 0, the common offset goes to the map.
    assert abs(res.offsets.sum()) < 1e-14 * pix.shape[0]
    np.testing.assert_allclose(res.offsets, offsets - offsets.mean(), rtol=0, atol=1e-12)
    seen = res.hits > 0
    np.testing.assert_allclose(res.map[seen], sky[seen] + offsets.mean(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.tod_clean, sky[pix] + offsets.mean(), rtol=0, atol=1e-12)
    assert np.all(res.map[~seen] == hp.UNSEEN)
    np.testing.assert_array_equal(res.hits, np.bincount(pix.ravel(), minlength=res.map.size))


def test_cg_convergence(paper_scan, rng):
    _, pix = paper_scan
    tod = rng.standard_normal(pix.shape[0])[:, None] + rng.standard_normal(pix.shape)
    loose = destripe(tod, pix, NSIDE, tol=1e-4)
    tight = destripe(tod, pix, NSIDE, tol=1e-12)
    assert loose.converged and tight.converged
    assert loose.residual <= 1e-4 and tight.residual <= 1e-12
    assert tight.iterations > loose.iterations
    assert tight.iterations < 100                  # Jacobi-preconditioned CG on 180 unknowns
    # The answer no longer moves once converged, and solves the normal equations.
    np.testing.assert_allclose(loose.offsets, tight.offsets, atol=1e-3 * np.abs(tight.offsets).max())
    stopped = destripe(tod, pix, NSIDE, tol=1e-14, maxiter=2)
    assert not stopped.converged and stopped.iterations == 2


def test_hand_made_crossing_pattern():
    """Two families of 'circles' (rows and columns of a grid) crossing at every pixel."""
    n = 8
    grid = np.arange(n * n).reshape(n, n)
    pix = np.concatenate([grid, grid.T])           # rings 0..7 horizontal, 8..15 vertical
    a = np.linspace(-1.0, 2.0, 2 * n)
    sky = np.sin(np.arange(n * n))
    res = destripe(a[:, None] + sky[pix], pix, 4, tol=1e-14)
    np.testing.assert_allclose(res.offsets, a - a.mean(), atol=1e-12)
    # Without the vertical family nothing crosses: every ring is its own component.
    alone = destripe(a[:n, None] + sky[grid], grid, 4)
    assert alone.n_components == n
    np.testing.assert_array_equal(alone.offsets, 0.0)


def test_destriping_one_over_f_reaches_white_level(paper_scan):
    """Paper Fig. 11: destriped 1/f noise lies close to the white-noise spectrum.

    One ring = 1 h = 60 spins, averaged at equal phase.  1/f slower than the dwell
    time survives as per-circle offsets (stripes); f_knee = 0.01 Hz is below the
    spin frequency (1/60 Hz), so what a per-circle offset cannot remove (1/f power
    at the spin harmonics) stays below white.
    """
    geom, pix = paper_scan
    nz = RadiometerNoise(net=PAPER_ERA.net, f_knee=0.01, slope=-1.0)
    rng = np.random.default_rng(2001)
    dwell = geom.mission_duration / geom.n_spin
    d = circle_noise(geom.n_spin, geom.n_samples, geom.spin_period, dwell, nz, rng, method="fft")
    w = circle_noise(geom.n_spin, geom.n_samples, geom.spin_period, dwell, nz.white_only(), rng,
                     method="fft")
    raw_map, hits = coadd(pix, d, NSIDE)
    white_map, _ = coadd(pix, w, NSIDE)
    res = destripe(d, pix, NSIDE)
    assert res.converged
    lo = slice(2, 16)
    c_raw, c_white, c_dest = (_cl(m, hits)[lo].mean() for m in (raw_map, white_map, res.map))
    assert c_raw > 20 * c_white                    # stripes dominate before destriping
    assert c_dest < 2 * c_white                    # close to the white level after
    assert c_dest > 0.5 * c_white
    # Offsets correlate with the true per-ring means of the 1/f stream.
    true_off = d.mean(axis=1) - d.mean()
    assert np.corrcoef(res.offsets, true_off)[0, 1] > 0.9


def test_input_validation():
    pix = np.zeros((2, 3), dtype=np.int64)
    with pytest.raises(ValueError):
        destripe(np.zeros((2, 4)), pix, 1)
    with pytest.raises(ValueError):
        destripe(np.zeros((2, 3)), pix.astype(float), 1)
    with pytest.raises(ValueError):
        destripe(np.zeros((2, 3)), pix + 12, 1)
    with pytest.raises(ValueError):
        destripe(np.zeros((2, 3)), pix, 3)
    with pytest.raises(ValueError):
        destripe(np.full((2, 3), np.nan), pix, 1)
    with pytest.raises(ValueError):
        destripe(np.zeros((2, 3)), pix, 1, tol=0.0)
    res = destripe(np.ones((2, 3)), pix, 1)         # consistent data: zero right-hand side
    assert res.iterations == 0 and res.residual == 0.0
    np.testing.assert_array_equal(res.offsets, 0.0)


def test_cg_terminates_in_as_many_steps_as_distinct_eigenvalues():
    """Rows x columns of an n x n grid: F^T Z F = (n/2) I - (1/2) B (B the row-column incidence) has, on the
    sum-zero subspace, only the eigenvalues n/2 and n, and a constant Jacobi diagonal n/2: conjugate gradients
    then converge in exactly 2 steps (Krylov space of dimension 2); steepest descent would not."""
    n = 8
    grid = np.arange(n * n).reshape(n, n)
    pix = np.concatenate([grid, grid.T])
    rng = np.random.default_rng(7)
    a = rng.standard_normal(2 * n)
    res = destripe(a[:, None] + rng.standard_normal(n * n)[pix], pix, 4, tol=1e-12)
    assert res.converged and res.iterations <= 2
    # exact solution after 2 steps: rounding of 16 unknowns of order 1
    np.testing.assert_allclose(res.offsets, a - a.mean(), rtol=0, atol=1e-12)


def test_offsets_sum_to_zero_within_each_connected_component():
    """Two rings sets on disjoint pixel pools are two components: each fixes its own common offset (module
    docstring), so the offsets are the true ones minus their mean over that component, not over all rings.
    Random revisits make the Jacobi diagonal uneven, so the preconditioned residual leaves the range of
    F^T Z F and only the per-component projection keeps the solution there."""
    rng = np.random.default_rng(3)
    n_ring, n_samp, pool = 10, 30, 40
    pix = rng.integers(0, pool, size=(2 * n_ring, n_samp))
    pix[n_ring:] += pool                              # second set on pixels pool .. 2 pool - 1
    a = rng.standard_normal(2 * n_ring)
    a[n_ring:] += 5.0                                 # very different common offsets
    res = destripe(a[:, None] + rng.standard_normal(2 * pool)[pix], pix, 4, tol=1e-13)
    assert res.converged and res.n_components == 2
    np.testing.assert_array_equal(res.component, np.repeat([0, 1], n_ring))
    expected = np.concatenate([a[:n_ring] - a[:n_ring].mean(), a[n_ring:] - a[n_ring:].mean()])
    # noiseless data: the least-squares solution is exact up to the CG tolerance and rounding
    np.testing.assert_allclose(res.offsets, expected, rtol=0, atol=1e-10)
