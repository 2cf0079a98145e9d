"""Scan-circle Fourier modes (paper eq. 1), white-noise reference and the Fourier figure."""
import math

import numpy as np
import pytest

from gsc_harmonic.analysis.fourier import (circle_from_modes, circle_modes, lfi_reference_modes, n_modes,
                                  white_noise_modes)
from gsc_harmonic.models.instrument import LFI30, Radiometer
from gsc_harmonic.units import JULIAN_YEAR_S

N_P = 180  # the paper's samples per circle


def _xi(n_p):
    return 2.0 * np.pi * np.arange(n_p) / n_p


def test_synthetic_cosines_amplitudes_and_phases():
    xi = _xi(N_P)
    comps = {1: (3.0e-6, 0.4), 2: (1.5e-6, -2.0), 7: (0.7e-6, 3.0), 33: (0.2e-6, -0.1), 89: (0.05e-6, 1.0)}
    mean = 2.5e-6
    g = mean + sum(a * math.sqrt(2.0) * np.cos(m * xi + p) for m, (a, p) in comps.items())
    a_m, xi0 = circle_modes(g)
    assert a_m.shape == (N_P // 2,) and xi0.shape == (N_P // 2,)
    # m = 0: a_0 sqrt(2) cos(xi0_0) = mean, a_0 = |mean| / sqrt(2), xi0_0 = 0
    assert a_m[0] == pytest.approx(mean / math.sqrt(2.0), rel=1e-12)
    assert xi0[0] == 0.0
    for m, (a, p) in comps.items():
        assert a_m[m] == pytest.approx(a, rel=1e-10)
        assert np.angle(np.exp(1j * (xi0[m] - p))) == pytest.approx(0.0, abs=1e-9)
    others = np.setdiff1d(np.arange(1, N_P // 2), list(comps))
    assert np.max(a_m[others]) < 1e-12 * max(a for a, _ in comps.values())


def test_negative_mean_and_nyquist_conventions():
    xi = _xi(N_P)
    g = -4.0 + 0.5 * np.cos(N_P // 2 * xi) - 0.25 * math.sqrt(2) * np.cos(3 * xi)  # Nyquist = (-1)^j
    a_m, xi0 = circle_modes(g, include_nyquist=True)
    assert a_m.shape == (N_P // 2 + 1,)
    assert a_m[0] == pytest.approx(4.0 / math.sqrt(2.0)) and xi0[0] == pytest.approx(np.pi)
    assert a_m[-1] == pytest.approx(0.5 / math.sqrt(2.0)) and xi0[-1] == 0.0
    assert a_m[3] == pytest.approx(0.25) and abs(np.angle(np.exp(1j * (xi0[3] - np.pi)))) < 1e-12
    # eq. (1) as the paper writes it (no Nyquist) cannot represent the (-1)^j term
    a_eq1, p_eq1 = circle_modes(g)
    resid = g - circle_from_modes(a_eq1, p_eq1, N_P)
    np.testing.assert_allclose(resid, 0.5 * np.cos(np.pi * np.arange(N_P)), atol=1e-12)


def test_works_per_circle_on_stream_matrices_and_axis(rng):
    n_s = 5
    g = rng.normal(size=(n_s, N_P))
    a_m, xi0 = circle_modes(g)
    assert a_m.shape == (n_s, N_P // 2)
    for i in range(n_s):
        a_i, p_i = circle_modes(g[i])
        np.testing.assert_array_equal(a_m[i], a_i)
        np.testing.assert_array_equal(xi0[i], p_i)
    a_t, p_t = circle_modes(g.T, axis=0)
    np.testing.assert_allclose(a_t.T, a_m, rtol=0, atol=1e-15)
    np.testing.assert_allclose(p_t.T, xi0, rtol=0, atol=1e-15)


@pytest.mark.parametrize("n_p", [180, 181, 16])
def test_parseval_and_round_trip_of_a_random_circle(rng, n_p):
    g = 1.0 + rng.normal(size=n_p)
    a_m, xi0 = circle_modes(g, include_nyquist=True)
    assert a_m.size == n_modes(n_p, include_nyquist=True)
    weight = np.ones(a_m.size)
    weight[0] = 2.0
    if n_p % 2 == 0:
        weight[-1] = 2.0
    # (1/n_p) sum g^2 = 2 a_0^2 + sum_{0<m<n_p/2} a_m^2 + 2 a_N^2; variance = the same without m = 0
    assert np.mean(g ** 2) == pytest.approx(np.sum(weight * a_m ** 2), rel=1e-12)
    assert np.var(g) == pytest.approx(np.sum(weight[1:] * a_m[1:] ** 2), rel=1e-12)
    np.testing.assert_allclose(circle_from_modes(a_m, xi0, n_p), g, rtol=0, atol=1e-12)


def test_rfft_equals_the_papers_linear_system(rng):
    """The paper solves a linear system for (a_m, xi0_m); on equispaced samples rfft is its exact solution."""
    n_p = 36
    g = rng.normal(size=n_p)
    xi = _xi(n_p)
    m = np.arange(n_p // 2)
    design = np.concatenate([np.cos(np.outer(xi, m)), -np.sin(np.outer(xi, m[1:]))], axis=1) * math.sqrt(2)
    coef, *_ = np.linalg.lstsq(design, g, rcond=None)  # a_m cos xi0, a_m sin xi0 (m >= 1)
    c, s = coef[: n_p // 2], np.concatenate([[0.0], coef[n_p // 2:]])
    a_m, xi0 = circle_modes(g)
    np.testing.assert_allclose(a_m, np.hypot(c, s), rtol=1e-10, atol=1e-14)
    ok = a_m[1:] > 1e-8
    np.testing.assert_allclose(np.exp(1j * xi0[1:][ok]), np.exp(1j * np.arctan2(s[1:], c[1:]))[ok], atol=1e-9)


def test_input_errors():
    with pytest.raises(ValueError, match="n_p >= 2"):
        circle_modes(np.ones(1))
    with pytest.raises(ValueError, match="non-finite"):
        circle_modes(np.array([1.0, np.nan, 2.0, 3.0]))
    with pytest.raises(ValueError):
        circle_modes(1.0)
    with pytest.raises(ValueError, match="sigma_per_sample"):
        white_noise_modes(-1.0, 180)
    with pytest.raises(ValueError, match="sigma_per_sample"):
        white_noise_modes(0.0, 180)  # "positive": zero noise has no reference
    with pytest.raises(ValueError, match="shapes differ"):
        circle_from_modes(np.ones(3), np.zeros(1), 8)  # would broadcast one phase to every mode
    with pytest.raises(ValueError, match="n_circles_averaged"):
        white_noise_modes(1.0, 180, 0.0)
    with pytest.raises(ValueError, match="statistic"):
        white_noise_modes(1.0, 180, statistic="median")
    with pytest.raises(ValueError, match="n_receivers"):
        lfi_reference_modes(180, 0)


@pytest.mark.parametrize("n_circles", [1, 7])
def test_white_noise_modes_by_monte_carlo(rng, n_circles):
    """E[a_m^2] = 2 sigma^2 / (n_p N) (0 < m < n_p/2), sigma^2 / (2 n_p N) at m = 0 and Nyquist."""
    sigma, n_real = 3.0e-5, 4000
    noise = rng.normal(scale=sigma, size=(n_real, n_circles, N_P)).mean(axis=1)  # average N circles
    a_m, _ = circle_modes(noise, include_nyquist=True)
    expect = white_noise_modes(sigma, N_P, n_circles, include_nyquist=True) ** 2
    emp = np.mean(a_m ** 2, axis=0)
    # a_m^2 is exponential (chi^2_2/2) for 0<m<n_p/2: rel. std of a mean of R draws 1/sqrt(R);
    # chi^2_1 at m = 0 and Nyquist: sqrt(2/R).  Five sigma per mode, and pooled over the 89 inner modes.
    inner = slice(1, N_P // 2)
    assert np.all(np.abs(emp[inner] / expect[inner] - 1) < 5 / math.sqrt(n_real))
    assert abs(np.mean(emp[inner] / expect[inner]) - 1) < 5 / math.sqrt(n_real * (N_P // 2 - 1))
    for k in (0, -1):
        assert abs(emp[k] / expect[k] - 1) < 5 * math.sqrt(2 / n_real)
    # statistic="mean": Rayleigh mean sqrt(pi/4) rms, half-normal sqrt(2/pi) rms
    mean_expect = white_noise_modes(sigma, N_P, n_circles, include_nyquist=True, statistic="mean")
    emp_mean = np.mean(a_m, axis=0)
    # std of a Rayleigh draw / its mean = sqrt(4/pi - 1) ~ 0.52; half-normal: sqrt(pi/2 - 1) ~ 0.76
    assert np.all(np.abs(emp_mean[inner] / mean_expect[inner] - 1) < 5 * 0.53 / math.sqrt(n_real))
    assert abs(emp_mean[0] / mean_expect[0] - 1) < 5 * 0.76 / math.sqrt(n_real)


def test_lfi_reference_modes_numbers():
    """Paper Sect. 4.1: LFI 30 GHz noise averaged over the circles spanning one FWHM of longitude."""
    n_circ = math.radians(33 / 60) / (2 * math.pi) * JULIAN_YEAR_S / 60.0
    assert LFI30.circles_per_fwhm() == pytest.approx(n_circ) and n_circ == pytest.approx(803.55, abs=0.01)
    for n_rec in (1, 4):
        ref = lfi_reference_modes(180, n_rec)
        tau = 60.0 / 180
        sigma = 232e-6 / math.sqrt(n_rec * tau)
        assert ref[5] == pytest.approx(sigma * math.sqrt(2 / (180 * n_circ)), rel=1e-12)
        # independent of n_p: NET sqrt(2 / (n T_spin N))
        assert lfi_reference_modes(720, n_rec)[5] == pytest.approx(ref[5], rel=1e-12)
    assert lfi_reference_modes(180, 1)[5] == pytest.approx(1.494e-6, rel=1e-3)
    assert lfi_reference_modes(180, 4)[5] == pytest.approx(0.747e-6, rel=1e-3)


def test_radiometer_validation_and_pixel_sensitivity():
    with pytest.raises(ValueError, match="net_k_sqrt_s"):
        Radiometer(net_k_sqrt_s=0.0)
    with pytest.raises(ValueError, match="n_receivers"):
        Radiometer(n_receivers=0)
    # sigma per FWHM^2 pixel, 1 yr, uniform coverage: NET / sqrt(n mission FWHM^2 / 4 pi)
    t_pix = JULIAN_YEAR_S * math.radians(33 / 60) ** 2 / (4 * math.pi)
    assert LFI30.sigma_fwhm_pixel(1) == pytest.approx(232e-6 / math.sqrt(t_pix), rel=1e-12)
    assert LFI30.sigma_fwhm_pixel(1) == pytest.approx(15.25e-6, rel=1e-3)
    assert LFI30.sigma_fwhm_pixel(4) == pytest.approx(LFI30.sigma_fwhm_pixel(1) / 2, rel=1e-12)
    assert LFI30.equivalent_sample_sigma(180, 180) == pytest.approx(232e-6 / math.sqrt(JULIAN_YEAR_S / 180 ** 2))


def test_plot_circle_modes_smoke(rng):
    from matplotlib.figure import Figure

    from gsc_harmonic.plots.fourier import plot_circle_modes

    xi = _xi(N_P)
    # a GSC-like stream per ring: two Galactic-plane crossings, power falling with m
    rings = {}
    for lam in (0, 120, 270):
        g = 5e-6 * np.exp(-0.5 * ((xi - np.pi / 2 - lam / 200) / 0.3) ** 2) \
            + 3e-6 * np.exp(-0.5 * ((xi - 3 * np.pi / 2) / 0.4) ** 2) + 1e-7 * rng.normal(size=N_P)
        rings[f"spin-axis longitude {lam} deg"] = circle_modes(g)[0]
    noise = {"white noise, 1 receiver": lfi_reference_modes(N_P, 1),
             "white noise, 4 receivers": float(lfi_reference_modes(N_P, 4)[1])}
    fig = plot_circle_modes(rings, noise, m_max=40)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 3
    for ax in fig.axes:
        assert ax.get_ylabel() and ax.get_yscale() == "log"
    assert fig.axes[-1].get_xlabel()
    import matplotlib.pyplot as plt
    plt.close(fig)
    with pytest.raises(ValueError):
        plot_circle_modes({}, noise)


def test_zero_mean_and_zero_nyquist_have_phase_zero():
    # m = 0 and Nyquist: xi0 = 0 for a coefficient >= 0, pi only below 0.  g = (1, 2, -1, -2) has
    # X_0 = 0 and X_2 = 1 - 2 - 1 + 2 = 0 exactly (integers), and X_1 = 2 - 4i: a_1 = sqrt(2) |X_1| / 4
    a_m, xi0 = circle_modes(np.array([1.0, 2.0, -1.0, -2.0]), include_nyquist=True)
    assert a_m[0] == 0.0 and a_m[2] == 0.0
    assert xi0[0] == 0.0 and xi0[2] == 0.0
    assert a_m[1] == pytest.approx(math.sqrt(2.0) * math.sqrt(20.0) / 4, rel=1e-15)
    assert xi0[1] == pytest.approx(math.atan2(-4.0, 2.0), rel=1e-15)


def test_two_samples_are_a_circle():
    # n_p = 2 (the stated minimum): g = (3, 1) is mean 2 plus a Nyquist term c (-1)^j, c = 1; eq. (1) has
    # one mode, m = 0 (a_0 = 2 / sqrt(2)); with the Nyquist term a = 1 / sqrt(2), xi0 = 0; exact round trip
    assert n_modes(2) == 1 and n_modes(2, include_nyquist=True) == 2
    a_m, xi0 = circle_modes(np.array([3.0, 1.0]), include_nyquist=True)
    np.testing.assert_allclose(a_m, [2.0 / math.sqrt(2.0), 1.0 / math.sqrt(2.0)], rtol=1e-15)
    np.testing.assert_array_equal(xi0, [0.0, 0.0])
    np.testing.assert_allclose(circle_from_modes(a_m, xi0, 2), [3.0, 1.0], rtol=0, atol=1e-15)
    a_1, _ = circle_modes(np.array([3.0, 1.0]))
    np.testing.assert_allclose(a_1, [2.0 / math.sqrt(2.0)], rtol=1e-15)


@pytest.mark.parametrize("statistic", ["rms", "mean"])
def test_white_noise_modes_of_an_odd_circle_have_no_nyquist_term(statistic):
    # odd n_p: every m >= 1 is below n_p / 2, E[a_m^2] = 2 sigma^2 / n_p (Rayleigh mean sqrt(pi/4) rms);
    # only m = 0 is real, sigma^2 / (2 n_p) (half-normal mean sqrt(2/pi) rms); include_nyquist changes nothing
    sigma, n_p = 2.0e-5, 181
    rms_inner, rms_0 = sigma * math.sqrt(2.0 / n_p), sigma / math.sqrt(2.0 * n_p)
    f_inner, f_0 = (1.0, 1.0) if statistic == "rms" else (math.sqrt(math.pi / 4), math.sqrt(2 / math.pi))
    for nyq in (False, True):
        got = white_noise_modes(sigma, n_p, include_nyquist=nyq, statistic=statistic)
        assert got.shape == (91,)
        assert got[0] == pytest.approx(f_0 * rms_0, rel=1e-14)
        np.testing.assert_allclose(got[1:], f_inner * rms_inner, rtol=1e-14)
