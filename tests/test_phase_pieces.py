"""scan.phase_pieces: spin phases, their half-angle cosines and sines, and the copies of a repeated circle,
each against numpy or exact rational arithmetic."""
from fractions import Fraction

import numpy as np
import pytest

from gsc_harmonic.scan.phase_pieces import PIECE, HalfPhase, spin_phase, tile_into


def _exact_phase(k, nu):
    """2 pi (k mod nu) / nu in [0, 2 pi), nu the float itself, by rational arithmetic."""
    nu = Fraction(nu)
    return np.array([float((Fraction(int(j)) / nu) % 1) for j in k]) * 2 * np.pi


@pytest.mark.parametrize("nu", [1.37 * 60.0, 1950.6, 32.50666 * 60.0])
def test_spin_phase_is_in_range_next_to_whole_spins(nu):
    # near k = q nu, k / nu in floating point can round up to the whole number q: r = k - q nu is then a hair
    # below 0 and must come back as nu minus a hair (a phase just below 2 pi, not below 0).  At nu = 82.2
    # every k = 411 m is such a sample (82.2 is a hair above 411 / 5 in binary).
    q = np.arange(1, 20001)
    k = np.unique(np.concatenate([np.round(q * nu) + d for d in (-1, 0, 1)]).astype(np.int64))
    w = spin_phase(k, nu)
    assert np.all((w >= 0.0) & (w < 2 * np.pi))
    sel = k[:: max(1, len(k) // 3000)]
    if nu == 1.37 * 60.0:
        sel = np.union1d(sel, 411 * np.arange(1, 200))
    # not modulo 2 pi: the value itself is the exact one to the round-off of 2 pi r / nu (~1e-15 rad)
    np.testing.assert_allclose(spin_phase(sel, nu), _exact_phase(sel, nu), rtol=0, atol=1e-12)


def test_spin_phase_whole_samples_per_spin_is_exact():
    k = np.array([0, 1, 1949, 1950, 1951, 10**12 + 7])
    # integer remainder, then one product: the round-off of 2 pi r / 1950 only (< 1e-15 rad)
    np.testing.assert_allclose(spin_phase(k, 1950.0), 2 * np.pi * (k % 1950) / 1950, rtol=0, atol=1e-14)


@pytest.mark.parametrize("nu", [318.738, 1950.0, 82.2])
def test_half_phase_cos_sin_are_those_of_half_the_spin_phase(nu):
    # cos(omega/2), sin(omega/2) from a table (whole nu) or by angle addition inside a piece of PIECE samples;
    # omega/2 may be counted from another turn (q and -q are one rotation), so (c, s) = +-(cos, sin) of
    # spin_phase / 2, sample by sample
    # what the compiled pointing reads: (c, s) = kernel_table at j0 ..., rotated by the piece's (ch, sh)
    half = HalfPhase(nu)
    tab_c, tab_s = half.kernel_table
    for lo in (0, 5 * PIECE + 123, 777_777 * PIECE + 1):
        hi = lo - lo % PIECE + PIECE
        j0, ch, sh = half.kernel_piece(lo, hi)
        cj, sj = tab_c[j0:j0 + hi - lo], tab_s[j0:j0 + hi - lo]
        assert cj.size == hi - lo  # the tiled table covers every piece
        c, s = cj * ch - sj * sh, cj * sh + sj * ch
        ref = 0.5 * spin_phase(np.arange(lo, hi), nu)
        along = c * np.cos(ref) + s * np.sin(ref)
        # |along| = 1 and no perpendicular part, to round-off (1e-12: the angle addition's error is ~1e-15)
        np.testing.assert_allclose(np.abs(along), 1.0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(c * np.sin(ref) - s * np.cos(ref), 0.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("shape", [(7,), (7, 3)])
def test_tile_into_is_the_periodic_index(shape):
    ring = np.arange(np.prod(shape), dtype=np.float64).reshape(shape)
    for j0 in range(7):
        for n in range(0, 26):
            out = np.full((n,) + shape[1:], -1.0)
            tile_into(ring, j0, out)
            # numpy's own periodic indexing of the ring: exact
            assert np.array_equal(out, ring[(j0 + np.arange(n)) % 7]), (j0, n)


def test_kernel_pieces_refuse_more_than_a_piece():
    # the compiled pointing reads PIECE entries of the tiled table from the offset, unchecked: a longer range
    # must be refused before it
    with pytest.raises(ValueError, match="more than a piece"):
        HalfPhase(1950.0).kernel_piece(7, 7 + PIECE + 1)
    with pytest.raises(ValueError, match="cross a piece boundary"):
        HalfPhase(1950.5).kernel_piece(PIECE - 1, PIECE + 1)
    assert HalfPhase(1950.0).kernel_piece(3 * 1950 + 5, 3 * 1950 + 5 + PIECE)[0] == 5
