"""The sky side of polarization: FITS T, Q, U (COSMO/IAU, frame rotation), the polarized Galaxy, config keys.

Conventions pinned here are stated in docs/conventions.md (#21-#24): Q, U in the
HEALPix COSMO convention, Q + iU = P exp(2i gamma) with gamma counted from the local
e_theta toward e_phi; POLCCONV = IAU negates U on reading; a frame change rotates the
T, E, B a_lm, so the polarization angle changes by the angle between the local meridians.
"""
from __future__ import annotations

import healpy as hp
import numpy as np
import pytest
from astropy.io import fits

from gsc_harmonic.config import ConfigError, SkyConfig
from gsc_harmonic.pipeline.paper_run import build_sky
from gsc_harmonic.sky.base import Sky
from gsc_harmonic.sky.fits import read_fits_sky
from gsc_harmonic.sky.galaxy import galaxy30
from gsc_harmonic.sky.galaxy_pol import POL_TARGETS, GalaxyPolParams, galaxy30_pol, polarization_statistics


def _basis(vec: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Local e_theta (south), e_phi (east) at unit vectors (3, ...)."""
    theta = np.arccos(np.clip(vec[2], -1.0, 1.0))
    phi = np.arctan2(vec[1], vec[0])
    e_t = np.array([np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi), -np.sin(theta)])
    e_p = np.array([-np.sin(phi), np.cos(phi), np.zeros_like(phi)])
    return e_t, e_p


def _angle(v: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """Angle of tangent vector(s) v at vec, from e_theta toward e_phi (COSMO)."""
    e_t, e_p = _basis(vec)
    return np.arctan2(np.sum(v * e_p, axis=0), np.sum(v * e_t, axis=0))


def test_healpy_e_b_signs():
    """+2 a_lm = -(E + iB) and Q + iU = sum +2a_lm +2Y_lm, with +2Y_lm = sqrt((l-2)!/(l+2)!) edth^2 Y_lm and
    edth f = -sin^s(theta) (d_theta + i/sin(theta) d_phi)(sin^-s(theta) f) on spin-s f: the i goes with e_phi,
    so U is counted from e_theta toward e_phi (COSMO).  (+2Y_20, +2Y_22 below were derived from edth^2 Y_2m.)"""
    lmax, nside = 4, 16
    theta, _ = hp.pix2ang(nside, np.arange(hp.nside2npix(nside)))
    y20 = 0.25 * np.sqrt(15.0 / (2.0 * np.pi)) * np.sin(theta) ** 2  # the spin-2 harmonic +2Y_20
    for k, (qi, ui) in ((1, (1, 2)), (2, (2, 1))):  # E -> Q, B -> U
        alm = np.zeros((3, hp.Alm.getsize(lmax)), complex)
        alm[k, hp.Alm.getidx(lmax, 2, 0)] = 1.0
        tqu = Sky(alm=alm).maps_tqu(nside)
        np.testing.assert_allclose(tqu[qi], -y20, rtol=0, atol=1e-14)
        assert np.all(tqu[ui] == 0.0) and np.all(tqu[0] == 0.0)
    # E_22 = 1, B_22 = -i: +2a_22 = -2, +2a_2,-2 = 0, so Q + iU = -2 +2Y_22 = -(sqrt5 / 4 sqrt pi)(1 - cos)^2 e^{2i phi}
    theta, phi = hp.pix2ang(nside, np.arange(hp.nside2npix(nside)))
    alm = np.zeros((3, hp.Alm.getsize(lmax)), complex)
    alm[1, hp.Alm.getidx(lmax, 2, 2)], alm[2, hp.Alm.getidx(lmax, 2, 2)] = 1.0, -1.0j
    _, q, u = Sky(alm=alm).maps_tqu(nside)
    ref = -np.sqrt(5.0) / (4.0 * np.sqrt(np.pi)) * (1.0 - np.cos(theta)) ** 2 * np.exp(2j * phi)
    np.testing.assert_allclose(q + 1j * u, ref, rtol=0, atol=1e-14)
    assert np.max(np.abs(q - 1j * u - ref)) > 1.0  # the IAU sense of U would be Q - iU


# Source: at the ecliptic direction of the centre of the nside-32 galactic pixel holding (l, b) = (250, 10) deg,
# i.e. ecliptic (lambda, beta) = (144.35, -42.25) deg, where the E -> G local meridians differ by 31.0 deg.
NSIDE_SRC, P_SRC, T_SRC, GAMMA_E_DEG, SIGMA_DEG = 32, 1.0e-3, 3.0e-3, 30.0, 5.0


def _point_source(tmp_path, *, iau: bool = False, header_conv: str | None = None):
    """A polarized Gaussian source written in ecliptic coordinates: (path, n_G, n_E, v_E)."""
    rot = hp.Rotator(coord=["E", "G"]).mat
    n_g = np.array(hp.pix2vec(NSIDE_SRC, hp.ang2pix(NSIDE_SRC, 250.0, 10.0, lonlat=True)))
    n_e = rot.T @ n_g
    e_t, e_p = _basis(n_e)
    v_e = np.cos(np.radians(GAMMA_E_DEG)) * e_t + np.sin(np.radians(GAMMA_E_DEG)) * e_p
    vec = np.array(hp.pix2vec(NSIDE_SRC, np.arange(hp.nside2npix(NSIDE_SRC))))
    prof = np.exp(-0.5 * (np.arccos(np.clip(n_e @ vec, -1, 1)) / np.radians(SIGMA_DEG)) ** 2)
    # the E-vector field: the source's vector projected on each tangent plane (smooth across the source)
    gamma = _angle(v_e[:, None] - (v_e @ vec)[None] * vec, vec)
    q, u = P_SRC * prof * np.cos(2 * gamma), P_SRC * prof * np.sin(2 * gamma)
    extra = [("POLCCONV", header_conv)] if header_conv else []
    path = tmp_path / ("src_iau.fits" if iau else "src.fits")
    hp.write_map(str(path), [T_SRC * prof, q, -u if iau else u], coord="E", column_units=["K", "K", "K"],
                 dtype=np.float64, extra_header=extra)
    return path, n_g, n_e, v_e


def _hand_rotated(n_g, v_e):
    """Expected galactic (T, Q, U) at the source: the E-vector rotated as a 3-vector, angle in the G basis."""
    v_g = hp.Rotator(coord=["E", "G"]).mat @ v_e
    gamma_g = _angle(v_g, n_g)
    return np.array([T_SRC, P_SRC * np.cos(2 * gamma_g), P_SRC * np.sin(2 * gamma_g)]), gamma_g


def test_rotated_polarized_point_source_matches_hand_rotation(tmp_path):
    path, n_g, n_e, v_e = _point_source(tmp_path)
    sky = read_fits_sky(path, pol=True)
    assert sky.polarized and sky.nside_native is None and sky.lmax_native == 2 * NSIDE_SRC
    tqu = sky.maps_tqu(NSIDE_SRC)[:, hp.vec2pix(NSIDE_SRC, *n_g)]
    expected, gamma_g = _hand_rotated(n_g, v_e)
    # the angle changes by the angle between the local meridians (here ~ +32 deg), P and T are kept
    chi = np.degrees(gamma_g) - GAMMA_E_DEG
    assert 25.0 < chi < 40.0
    # map2alm (10 iterations) of a 5 deg source at nside 32, lmax 64: measured <= 3e-7 of P; held to 1e-5
    np.testing.assert_allclose(tqu, expected, rtol=0, atol=1e-5 * P_SRC)
    # the answer a frame change without the spin-2 rotation would give is far off
    naive = P_SRC * np.array([np.cos(np.radians(2 * GAMMA_E_DEG)), np.sin(np.radians(2 * GAMMA_E_DEG))])
    assert np.max(np.abs(tqu[1:] - naive)) > 0.3 * P_SRC
    # ... and so is the opposite sense of rotation (angle - chi instead of + chi)
    wrong = P_SRC * np.array([np.cos(np.radians(2 * (GAMMA_E_DEG - chi))), np.sin(np.radians(2 * (GAMMA_E_DEG - chi)))])
    assert np.max(np.abs(tqu[1:] - wrong)) > 0.3 * P_SRC


def test_iau_file_is_read_as_cosmo(tmp_path):
    path_c, n_g, _, v_e = _point_source(tmp_path)
    path_i, *_ = _point_source(tmp_path, iau=True, header_conv="IAU")
    cosmo = read_fits_sky(path_c, pol=True).alm_teb(2 * NSIDE_SRC)
    iau = read_fits_sky(path_i, pol=True).alm_teb(2 * NSIDE_SRC)
    np.testing.assert_array_equal(iau, cosmo)
    # the same file without POLCCONV: the argument or the configuration's default says IAU
    (tmp_path / "bare").mkdir()
    bare, *_ = _point_source(tmp_path / "bare", iau=True)
    np.testing.assert_array_equal(read_fits_sky(bare, pol=True, pol_convention="iau").alm_teb(2 * NSIDE_SRC), cosmo)
    np.testing.assert_array_equal(read_fits_sky(bare, pol=True, default_pol_convention="IAU").alm_teb(64), cosmo)
    assert np.max(np.abs(read_fits_sky(bare, pol=True).alm_teb(64)[1:] - cosmo[1:])) > 1e-6  # default COSMO
    # a header wins over the default, and disagrees with an explicit argument
    np.testing.assert_array_equal(read_fits_sky(path_i, pol=True, default_pol_convention="COSMO").alm_teb(64), cosmo)
    with pytest.raises(ValueError, match=r"src_iau\.fits.*POLCCONV='IAU'.*'COSMO'"):
        read_fits_sky(path_i, pol=True, pol_convention="COSMO")


def test_galactic_tqu_file_is_read_as_is_with_units_and_u_flip(tmp_path):
    nside = 8
    rng = np.random.default_rng(3)
    tqu = rng.standard_normal((3, hp.nside2npix(nside)))
    path = tmp_path / "g.fits"
    hp.write_map(str(path), hp.reorder(tqu, r2n=True), nest=True, coord="G", column_units=["mK", "uK", "K_RJ"],
                 dtype=np.float64, extra_header=[("POLCCONV", "IAU")])
    sky = read_fits_sky(path, pol=True)
    assert sky.polarized and sky.nside_native == nside
    got = sky.maps_tqu(nside)
    np.testing.assert_allclose(got[0], tqu[0] * 1e-3, rtol=1e-15)
    np.testing.assert_allclose(got[1], tqu[1] * 1e-6, rtol=1e-15)
    np.testing.assert_allclose(got[2], -tqu[2], rtol=1e-15)  # IAU -> COSMO
    # pol="auto" reads T, Q, U from a three-field table; pol=False the intensity only
    assert read_fits_sky(path, pol="auto").polarized
    t_only = read_fits_sky(path)
    assert not t_only.polarized
    np.testing.assert_allclose(t_only.map(nside), tqu[0] * 1e-3, rtol=1e-15)


def test_polarized_fits_errors_name_file_and_field(tmp_path):
    nside = 8
    npix = hp.nside2npix(nside)
    one = tmp_path / "one.fits"
    hp.write_map(str(one), np.ones(npix), coord="G", column_units="K", dtype=np.float64)
    with pytest.raises(ValueError, match=r"one\.fits.*field 1 \(Q\).*1 field"):
        read_fits_sky(one, pol=True)
    with pytest.raises(ValueError, match=r"one\.fits.*field 0 \(T\).*pol_convention='IAU'.*polarized-only"):
        read_fits_sky(one, pol_convention="IAU")
    with pytest.raises(ValueError, match=r"one\.fits.*field 0 \(T\).*polarized-only"):
        read_fits_sky(one, pol="auto", pol_convention="IAU")
    assert not read_fits_sky(one, pol="auto").polarized
    # Q with a different length (a nside-4 column beside nside-8 T and U)
    bad = tmp_path / "lengths.fits"
    cols = [fits.Column(name="T", format="64D", array=np.ones((12, 64))),
            fits.Column(name="Q", format="16D", array=np.ones((12, 16))),
            fits.Column(name="U", format="64D", array=np.ones((12, 64)))]
    hdu = fits.BinTableHDU.from_columns(cols)
    hdu.header.update({"PIXTYPE": "HEALPIX", "ORDERING": "RING", "COORDSYS": "G"})
    fits.HDUList([fits.PrimaryHDU(), hdu]).writeto(bad)
    with pytest.raises(ValueError,
                       match=r"lengths\.fits.*field 1 \(Q, 'Q'\) holds 192 values.*field 0 \(T, 'T'\) holds 768"):
        read_fits_sky(bad, pol=True)
    # NaN / UNSEEN in Q or U without a fill rule
    tqu = np.ones((3, npix))
    tqu[2, [3, 4]] = hp.UNSEEN
    tqu[1, 9] = np.nan
    holes = tmp_path / "holes.fits"
    hp.write_map(str(holes), tqu, coord="G", column_units="K", dtype=np.float64)
    with pytest.raises(ValueError, match=r"holes\.fits', field 1 \(Q\): 1 of 768 pixels.*fill"):
        read_fits_sky(holes, pol=True)
    filled = read_fits_sky(holes, pol=True, fill="zero").maps_tqu(nside)
    assert filled[1, 9] == 0.0 and np.all(filled[2, [3, 4]] == 0.0) and filled[2, 5] == 1.0
    with pytest.raises(ValueError, match=r"field=1.*0, 1, 2"):
        read_fits_sky(holes, pol=True, field=1)
    with pytest.raises(ValueError, match="pol must be"):
        read_fits_sky(holes, pol="yes")
    bad_conv = tmp_path / "conv.fits"
    hp.write_map(str(bad_conv), np.ones((3, npix)), coord="G", dtype=np.float64, column_units="K",
                 extra_header=[("POLCCONV", "HEALPIX")])
    with pytest.raises(ValueError, match=r"conv\.fits.*unknown POLCCONV 'HEALPIX'"):
        read_fits_sky(bad_conv, pol=True)


# ---------------------------------------------------------- galaxy30_pol --

@pytest.fixture(scope="module")
def galaxy_pol():
    return galaxy30_pol()


def test_galaxy_pol_t_is_galaxy30_bit_for_bit(galaxy_pol):
    teb = galaxy_pol.alm_teb(383)
    np.testing.assert_array_equal(teb[0], galaxy30().alm(383))
    assert galaxy_pol.polarized and np.any(teb[1] != 0) and np.any(teb[2] != 0)
    small = galaxy30_pol(nside=32, seed=5, fwhm_deg=3.0)
    np.testing.assert_array_equal(small.alm(95), galaxy30(nside=32, seed=5, fwhm_deg=3.0).alm(95))


@pytest.mark.parametrize("key", sorted(POL_TARGETS))
def test_galaxy_pol_statistics_match_published_windows(galaxy_pol, key):
    # Kogut et al. 2007 (WMAP 23 GHz): 2-4 % in the plane, rising to over 20 % at high latitude;
    # P of order 10 uK at 30 GHz, high latitude (module docstring of gsc_harmonic.sky.galaxy_pol)
    lo, hi = POL_TARGETS[key]
    value = polarization_statistics(galaxy_pol, nside=128)[key]
    assert lo <= value <= hi, (key, value, (lo, hi))


def test_galaxy_pol_structure(galaxy_pol):
    st = polarization_statistics(galaxy_pol, nside=128)
    assert st["frac_spur"] > st["frac_median_high"]  # the Spur is more polarized than the diffuse halo
    assert st["perpendicular_plane"] > 0.9  # disk E-vectors perpendicular to the plane (B along it)
    assert st["P_max_K"] < 0.2e-3
    t, q, u = galaxy_pol.maps_tqu(64)
    assert np.all(np.hypot(q, u) < 0.75 * t)  # never above the synchrotron maximum
    # the coherent field points toward l = 80 deg: the plane is depolarized there, not at l = 170
    def p_at(l_deg):
        return np.hypot(q, u)[hp.ang2pix(64, l_deg, 0.0, lonlat=True)] / t[hp.ang2pix(64, l_deg, 0.0, lonlat=True)]
    assert p_at(80.0) < 0.3 * p_at(170.0)


def test_galaxy_pol_seed_and_params():
    a = galaxy30_pol(nside=16, seed=2).alm_teb(47)
    np.testing.assert_array_equal(a, galaxy30_pol(nside=16, seed=2).alm_teb(47))
    assert np.max(np.abs(galaxy30_pol(nside=16, seed=3).alm_teb(47)[1] - a[1])) > 0
    quiet = galaxy30_pol(nside=16, seed=2, pol_params=GalaxyPolParams(
        thin_frac=0, thick_frac=0, halo_frac=0, loop_frac=0, bulge_frac=0)).alm_teb(47)
    assert np.all(quiet[1:] == 0.0)
    with pytest.raises(ValueError, match="halo_frac"):
        GalaxyPolParams(halo_frac=0.9)


# ---------------------------------------------------------------- config --

def test_sky_config_pol_keys_and_build_sky():
    cfg = SkyConfig(source="maps/sky.fits", nside=16, pol_convention="iau")
    assert cfg.pol_convention == "IAU" and cfg.is_file
    cfg = SkyConfig(source="cmb_pol", nside=16, cmb_r=0.01)
    assert not cfg.is_file and cfg.cmb_r == 0.01
    assert SkyConfig().pol_convention == "COSMO" and SkyConfig().cmb_r == 0.0
    sky = build_sky(SkyConfig(source="galaxy30_pol", nside=16, seed=4))
    assert sky.polarized
    np.testing.assert_array_equal(sky.alm(47), galaxy30(nside=16, seed=4).alm(47))
    cmb = build_sky(SkyConfig(source="cmb_pol", nside=16, seed=4, cmb_r=0.1))
    assert cmb.polarized and cmb.lmax_native == 47
    with pytest.raises(ConfigError, match=r"sky\.pol_convention.*'HEALPIX'.*'COSMO', 'IAU'"):
        SkyConfig(pol_convention="HEALPIX")
    with pytest.raises(ConfigError, match=r"sky\.cmb_r.*-0\.1"):
        SkyConfig(cmb_r=-0.1)
    with pytest.raises(ConfigError, match=r"sky\.cmb_r.*expected a number"):
        SkyConfig(cmb_r="0.1")
    with pytest.raises(ConfigError, match=r"sky\.source.*'galaxy30_pol'"):
        SkyConfig(source="galaxy_pol")


def _galpol_parts(nside, comp_name, pol_params):
    """galaxy30_pol_maps with one unit component switched on (all others 0), at nside, and the pixel angles."""
    from gsc_harmonic.sky.galaxy import Galaxy30Params
    from gsc_harmonic.sky.galaxy_pol import galaxy30_pol_maps
    npix = hp.nside2npix(nside)
    comp = {k: np.zeros(npix) for k in ("thin", "thick", "halo", "loop", "bulge", "regions")}
    comp[comp_name] = np.ones(npix)
    p = Galaxy30Params()
    q, u = galaxy30_pol_maps(comp, p, pol_params, 3, 3 * nside - 1)
    theta, phi = hp.pix2ang(nside, np.arange(npix))
    return q, u, theta, phi, p


def test_galaxy_pol_coherent_angles_in_closed_form():
    """No turbulence.  Disk: B = (cos l_B, sin l_B, 0); on the HEALPix basis B.e_theta = a = cos(theta) cos(phi - l_B),
    B.e_phi = b = sin(l_B - phi), |B_perp|^2 = a^2 + b^2, and an E-vector perpendicular to B_perp with
    P = f A |B_perp|^2 is Q + iU = -f A (a + ib)^2 (COSMO).  Loop I: an E-vector toward the centre c,
    Q + iU = f A (c.e_theta + i c.e_phi)^2 / |...|^2 (g = 1)."""
    quiet = GalaxyPolParams(angle_rms_deg=0.0, frac_eps=0.0)
    q, u, theta, phi, p = _galpol_parts(16, "thin", quiet)
    lb = np.radians(quiet.field_l_deg)
    a, b = np.cos(theta) * np.cos(phi - lb), np.sin(lb - phi)
    ref = -quiet.thin_frac * p.thin_K * (a + 1j * b) ** 2
    # closed form against the vector construction: rounding (1e-12 of the amplitude)
    np.testing.assert_allclose(q + 1j * u, ref, rtol=0, atol=1e-12 * quiet.thin_frac * p.thin_K)
    q, u, theta, phi, p = _galpol_parts(16, "loop", quiet)
    lc, bc = np.radians(p.loop_l_deg), np.radians(p.loop_b_deg)
    c = np.array([np.cos(bc) * np.cos(lc), np.cos(bc) * np.sin(lc), np.sin(bc)])
    e_t = np.array([np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi), -np.sin(theta)])
    e_p = np.array([-np.sin(phi), np.cos(phi), np.zeros_like(phi)])
    z = c @ e_t + 1j * (c @ e_p)
    ref = quiet.loop_frac * p.loop_K * z ** 2 / np.abs(z) ** 2
    np.testing.assert_allclose(q + 1j * u, ref, rtol=0, atol=1e-12 * quiet.loop_frac * p.loop_K)


def test_galaxy_pol_turbulence_laws():
    """Fraction modulation M = exp(eps h - eps^2/2) with h a unit-rms field without monopole (l >= 2): the pixel
    mean of log M is -eps^2/2 and its rms about it eps; h has C_l ~ l^-2.  The angle field is
    radians(angle_rms_deg) times the first unit-rms field of default_rng((seed, 1)) (the documented stream)."""
    from gsc_harmonic.sky.galaxy import CALIBRATION_LMAX
    from gsc_harmonic.sky.random import alm_rms, gaussian_alm
    nside, eps = 32, 0.3
    base = GalaxyPolParams(angle_rms_deg=0.0, frac_eps=0.0)
    q0, u0, *_ = _galpol_parts(nside, "thin", base)
    q, u, *_ = _galpol_parts(nside, "thin", GalaxyPolParams(angle_rms_deg=0.0, frac_eps=eps))
    log_m = np.log(np.hypot(q, u) / np.hypot(q0, u0))
    good = np.hypot(q0, u0) > 1e-3 * np.hypot(q0, u0).max()
    assert good.mean() > 0.95
    # pixel quadrature of a band-limited field with no monopole at nside 32: 1e-3 absolute on means of order 0.05
    assert log_m[good].mean() == pytest.approx(-0.5 * eps ** 2, abs=3e-3)
    assert log_m[good].std() == pytest.approx(eps, rel=0.05)         # unit rms up to pixelisation and the mask
    h = np.where(good, (log_m + 0.5 * eps ** 2) / eps, 0.0)
    cl = hp.anafast(h, lmax=40)
    ell = np.arange(4, 41)
    slope = np.polyfit(np.log(ell), np.log(cl[4:41]), 1)[0]
    assert slope == pytest.approx(-2.0, abs=0.4)                       # cosmic variance of 37 multipoles
    # the angle field: replay of the documented stream
    q, u, *_ = _galpol_parts(nside, "thin", GalaxyPolParams(angle_rms_deg=15.0, frac_eps=0.0))
    dgamma = 0.5 * np.angle((q + 1j * u) / (q0 + 1j * u0))
    lmax = 3 * nside - 1
    cl_t = np.zeros(lmax + 1)
    cl_t[2:] = np.arange(2, lmax + 1) ** -2.0
    alm = gaussian_alm(cl_t, np.random.default_rng((3, 1)))
    field = hp.alm2map(alm / alm_rms(alm, min(lmax, CALIBRATION_LMAX)), nside, lmax=lmax, pixwin=False)
    # exact replay; angles wrapped to (-pi/2, pi/2] by the half-angle: 1e-9 rad
    np.testing.assert_allclose(dgamma[good], np.radians(15.0) * field[good], rtol=0, atol=1e-9)


def test_galaxy_pol_e_b_are_the_spin2_smoothed_expansion_of_its_q_u():
    """E, B = healpy.map2alm(pol=True, 3 iterations) of the model's Q, U (COSMO, U as built), times the spin-2
    Gaussian window healpy.gauss_beam(pol=True) (columns 1, 2; not the scalar one); the smoothed sky's Q, U
    follow the model's, sign included."""
    from gsc_harmonic.sky.galaxy import galaxy30_parts
    from gsc_harmonic.sky.galaxy_pol import galaxy30_pol_maps
    nside, seed, fwhm = 16, 3, 10.0
    t_alm, comp, p = galaxy30_parts(nside, seed, fwhm_deg=fwhm)
    lmax = hp.Alm.getlmax(t_alm.size)
    q, u = galaxy30_pol_maps(comp, p, GalaxyPolParams(), seed, lmax)
    teb = np.asarray(hp.map2alm([np.zeros_like(q), q, u], lmax=lmax, iter=3, pol=True, use_pixel_weights=False))
    bl = hp.gauss_beam(np.radians(fwhm), lmax=lmax, pol=True)
    sky = galaxy30_pol(nside, seed, fwhm_deg=fwhm)
    got = sky.alm_teb(lmax)
    for k in (1, 2):
        # the same healpy operations: rounding (the spin-2 and scalar windows differ by 1 % at l = 47 for 10 deg)
        np.testing.assert_allclose(got[k], hp.almxfl(teb[k], bl[:, k]), rtol=0, atol=1e-12 * np.abs(got[k]).max())
    _, qs, us = sky.maps_tqu(2 * nside)
    assert np.corrcoef(qs, q)[0, 1] > 0.9 and np.corrcoef(us, u)[0, 1] > 0.9   # measured 0.99 at 3 deg


def test_galaxy_pol_params_reject_a_monopole_turbulence():
    """turb_lmin >= 1: C_l ~ l^slope diverges at l = 0."""
    assert GalaxyPolParams(turb_lmin=1).turb_lmin == 1
    with pytest.raises(ValueError, match="turb_lmin"):
        GalaxyPolParams(turb_lmin=0)
