"""The direct sum's all-sky path in several pixel blocks, its edge refinement there, its diagnostics and input checks.

The all-sky path splits the pixels in blocks of ~BLOCK_ELEMENTS / (samples per block); with many samples
per block (``chunk``) a sum runs over several pixel blocks.  Every pixel must be counted once, and a
refined edge pixel must be refined at its own (RING) position, whatever block it falls in: checked
against closed forms (HEALPix pixels tile the sphere, so a uniform full-sphere J sums to 4 pi exactly)
and against the disc path, which selects its pixels by ``query_disc`` instead.
"""
import healpy as hp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gsc_harmonic.beams.base import Pattern
from gsc_harmonic.beams.regions import Region
from gsc_harmonic.convolve.direct import BLOCK_ELEMENTS, convolve_direct, solid_angle_direct
from gsc_harmonic.sky.base import Sky
from gsc_harmonic.sky.random import bandlimited_sky

DEG = np.pi / 180.0


class Uniform(Pattern):
    name = "uniform"

    def _power(self, theta, phi):
        return np.ones_like(theta)


class Tilted(Pattern):
    """J = 1 + 0.4 cos(phi) + 0.5 sin(phi): of order 1 on every edge (significant, so refined)."""

    name = "tilted"

    def _power(self, theta, phi):
        return 1.0 + 0.4 * np.cos(phi) + 0.5 * np.sin(phi)


def _frames(n, seed):
    return np.ascontiguousarray(np.transpose(Rotation.random(n, random_state=seed).as_matrix(), (0, 2, 1)))


def _constant_sky(t0):
    return Sky(alm=np.array([t0 * np.sqrt(4 * np.pi)], dtype=complex), name="constant")


def _random_sky(rng, lmax):
    # C_l ~ 1 / (l + 1)^2, 1 mK rms: any band-limited sky serves these identities
    return bandlimited_sky(lmax, rng, spectrum=lambda ell: 1.0 / (ell + 1.0) ** 2, amplitude_K=1e-3)


NSIDE, NFRAMES = 64, 32
assert BLOCK_ELEMENTS // NFRAMES < hp.nside2npix(NSIDE)  # one block of 32 samples spans two pixel blocks


def test_allsky_in_several_pixel_blocks_counts_every_pixel_once():
    # uniform J over the whole sphere, constant T0: G = T0 sum_p Omega_pix / norm = 4 pi T0 / norm exactly
    # (to round-off, 1e-12); one pixel lost or doubled per block is a relative 2e-5
    g = convolve_direct(_frames(NFRAMES, 1), _constant_sky(2.5), Region("all", Uniform(), 0.0, np.pi),
                        nside=NSIDE, norm=3.0, method="allsky", chunk=NFRAMES)
    np.testing.assert_allclose(g, 2.5 * 4 * np.pi / 3.0, rtol=1e-12)


def test_allsky_edge_refinement_in_several_pixel_blocks_equals_the_disc_path():
    # a band with significant sharp edges at 17 and 34 deg (J ~ 1 there): both paths refine the same edge
    # pixels at the same 16 sub-pixels, so they agree to round-off (1e-12 of the signal; measured 4e-15); a
    # refinement at the wrong pixel (a block-relative index) is off by the edge pixels' share, ~1e-3
    rng = np.random.default_rng(77)
    sky = _random_sky(rng, 32)
    region = Region("band", Tilted(), 0.3, 0.6)
    frames = _frames(NFRAMES, 2)
    kw = dict(nside=NSIDE, norm=1.0, edge_refine=2)
    allsky = convolve_direct(frames, sky, region, method="allsky", chunk=NFRAMES, **kw)
    disc = convolve_direct(frames, sky, region, method="disc", **kw)
    np.testing.assert_allclose(allsky, disc, rtol=0, atol=1e-12 * np.max(np.abs(disc)))
    # and the refined constant-sky sum is the band's area, 2 pi (cos lo - cos hi), to the refined pixel error
    area = convolve_direct(frames[:8], _constant_sky(1.0), region, nside=NSIDE, norm=1.0, method="allsky",
                           chunk=NFRAMES)
    # measured 1.3e-4 at the default level 3 (2.4e-3 unrefined)
    np.testing.assert_allclose(area, 2 * np.pi * (np.cos(0.3) - np.cos(0.6)), rtol=5e-4)


def test_solid_angle_direct_is_the_constant_sky_sum_in_its_frame():
    # solid_angle_direct(frame=F) is the pixel sum of J laid in the frame F: the constant-sky G of F with
    # norm 1, to round-off (1e-13); laid in another frame (F transposed) it differs by the pixelisation
    # error of the sharp edges (measured 1.8e-4 at nside 32)
    region = Region("band", Tilted(), 0.2, 0.5)
    frame = _frames(1, 9)[0]
    est = solid_angle_direct(region, 32, frame=frame)
    g = convolve_direct(frame[None], _constant_sky(1.0), region, nside=32, norm=1.0)[0]
    assert est == pytest.approx(g, rel=1e-13)
    assert est == pytest.approx(2 * np.pi * (np.cos(0.2) - np.cos(0.5)), rel=2e-3)  # the band's area; measured 3.4e-4


def test_edge_refine_levels_up_to_six_are_accepted():
    # level 6 (4096 sub-pixels) is the documented maximum; it brings a coarse band's sum to its area
    region = Region("band", Uniform(), 0.3, 0.6)
    frames = _frames(2, 3)
    area = 2 * np.pi * (np.cos(0.3) - np.cos(0.6))
    errs = [np.max(np.abs(convolve_direct(frames, _constant_sky(1.0), region, nside=8, norm=1.0,
                                          edge_refine=lev) - area)) / area for lev in (0, 6)]
    assert errs[1] < 0.1 * errs[0]  # measured: 7.9e-2 -> 4.1e-5
    with pytest.raises(ValueError, match="edge_refine"):
        convolve_direct(frames, _constant_sky(1.0), region, nside=8, norm=1.0, edge_refine=7)
    with pytest.raises(ValueError, match="edge_refine"):
        convolve_direct(frames, _constant_sky(1.0), region, nside=8, norm=1.0, edge_refine=-1)


@pytest.mark.parametrize("nside", [3, 12, 48, 100])
def test_nside_that_is_not_a_power_of_two_is_refused_by_the_direct_sum(nside):
    # healpy's RING functions accept any nside, its NESTED sub-pixels (the edge refinement) do not: the
    # direct sum refuses such an nside itself, naming the rule, before any healpy call
    region = Region("band", Uniform(), 0.3, 0.6)
    with pytest.raises(ValueError, match=r"nside must be an integer power of 2"):
        convolve_direct(_frames(2, 3), _constant_sky(1.0), region, nside=nside, norm=1.0)
    with pytest.raises(ValueError, match=r"nside must be an integer power of 2"):
        solid_angle_direct(region, nside)


def test_frames_orthonormal_to_the_stated_tolerance():
    # FRAME_TOL = 1e-6: a frame off by 1e-8 (round-off of a computed rotation) is taken, one off by 1e-4
    # (a frame a bug has skewed, ~20 arcsec) is refused, naming the test it failed
    region = Region("band", Uniform(), 0.3, 0.6)
    frames = _frames(3, 5)
    ok = frames.copy()
    ok[1, 0, 0] += 1e-8
    assert np.all(np.isfinite(convolve_direct(ok, _constant_sky(1.0), region, nside=8, norm=1.0)))
    bad = frames.copy()
    bad[1, 0, 0] += 1e-4
    with pytest.raises(ValueError, match=r"frames\[1\] is not a right-handed orthonormal triad"):
        convolve_direct(bad, _constant_sky(1.0), region, nside=8, norm=1.0)


def test_all_sky_sum_of_an_unpolarized_pair_takes_the_intensity_path_bit_for_bit():
    # docs/conventions.md #25: an intensity-only sky seen by a polarized region, and a polarized sky seen by
    # an unpolarized one, give the intensity sum bit for bit -- here on the all-sky path, whose pixel blocks
    # (hence summation order) differ between the intensity and the polarized sums
    from gsc_harmonic.beams.analytic import PolarizedGaussianPattern

    rng = np.random.default_rng(12)
    lmax = 16
    n = hp.Alm.getsize(lmax)
    teb = (rng.normal(size=(3, n)) + 1j * rng.normal(size=(3, n))) * 1e-3
    teb[:, :lmax + 1] = teb[:, :lmax + 1].real
    teb[1:, :2] = 0.0  # E, B from l = 2
    pol_sky, t_sky = Sky(alm=teb, name="polarized"), Sky(alm=teb[0], name="T only")
    pol = PolarizedGaussianPattern(30 * DEG, cross_level=0.2)
    pol_region = Region("far", pol, 5 * DEG, np.pi)
    plain_region = Region("far", PatternFromPower(pol), 5 * DEG, np.pi)
    frames = _frames(12, 6)  # 12 samples: one intensity pixel block, two polarized ones at nside 64
    kw = dict(nside=NSIDE, norm=1.0, method="allsky")
    plain = convolve_direct(frames, t_sky, plain_region, **kw)
    assert np.array_equal(convolve_direct(frames, t_sky, pol_region, **kw), plain)
    assert np.array_equal(convolve_direct(frames, pol_sky, plain_region, **kw), plain)
    # while the polarized pair does see Q, U (far above round-off)
    seen = convolve_direct(frames[:2], pol_sky, pol_region, **kw)
    assert np.max(np.abs(seen - plain[:2])) > 1e-3 * np.max(np.abs(plain))


class PatternFromPower(Pattern):
    """The power of ``inner`` without its polarized response."""

    def __init__(self, inner):
        self.inner, self.name = inner, f"power of {inner.name}"

    def _power(self, theta, phi):
        return self.inner._power(theta, phi)


def test_disc_sum_with_the_pixel_table_above_nside_256():
    # above nside 256 the pixel-centre table is built afresh (not cached); the disc path takes it when the
    # discs cover the sky a few times (here 4 caps of 30 deg at nside 512).  Dipole sky T = d.n, uniform J
    # on the cap: G = (z_bf . d) pi sin^2(30 deg) / norm exactly; the refined sharp edge leaves ~1e-5 of
    # |d| pi sin^2(30 deg) (measured 1.5e-6), a table in the wrong pixel order an error of order one
    d = np.array([0.3, -0.5, 0.8])
    alm = np.zeros(hp.Alm.getsize(1), dtype=complex)
    alm[hp.Alm.getidx(1, 1, 0)] = np.sqrt(4 * np.pi / 3) * d[2]
    alm[hp.Alm.getidx(1, 1, 1)] = np.sqrt(2 * np.pi / 3) * (-d[0] + 1j * d[1])
    frames = _frames(4, 8)
    g = convolve_direct(frames, Sky(alm=alm, name="dipole"), Region("cap", Uniform(), 0.0, 30 * DEG), nside=512,
                        norm=1.0, method="disc")
    scale = np.linalg.norm(d) * np.pi * np.sin(30 * DEG) ** 2
    np.testing.assert_allclose(g, (frames[:, 2] @ d) * np.pi * np.sin(30 * DEG) ** 2, rtol=0, atol=2e-5 * scale)


def test_beam_centred_on_pixel_centres_counts_the_centre_pixel():
    # beam centre z_bf exactly on a pixel centre n_p: n_p . z_bf rounds to 1 or just above it, and the
    # pixel is at theta_bf = 0 (arccos of the clipped cosine), inside [0, theta_hi].  With a cap smaller
    # than a pixel and the plain centre sum (edge_refine = 0) the sum is that pixel alone:
    # G = J T_p Omega_pix / norm, J = 1 (to round-off, 1e-12); a NaN theta_bf would drop the pixel
    nside = 64
    rng = np.random.default_rng(99)
    pix = rng.choice(hp.nside2npix(nside), 300, replace=False)
    z = np.transpose(hp.pix2vec(nside, pix))
    x = np.cross(z, rng.normal(size=(pix.size, 3)))
    x /= np.linalg.norm(x, axis=1)[:, None]
    frames = np.ascontiguousarray(np.stack([x, np.cross(z, x), z], axis=1))
    tmap = np.zeros(hp.nside2npix(nside))
    tmap[pix] = rng.uniform(1.0, 2.0, pix.size)
    region = Region("main", Uniform(), 0.0, 0.2 * hp.nside2resol(nside))
    for method in ("disc", "allsky"):
        g = convolve_direct(frames, Sky(map=tmap), region, nside=nside, norm=2.0, method=method, edge_refine=0)
        expected = tmap[pix] * hp.nside2pixarea(nside) / 2.0
        np.testing.assert_allclose(g, expected, rtol=1e-12, err_msg=method)
