"""PolarizedGaussianPattern against its closed form (docs/conventions.md #30, #31), and analytic-pattern bounds.

With G the elliptical Gaussian (x' = t cos(phi - psi0), y' = t sin(phi - psi0); sigma_a = sigma sqrt r,
sigma_b = sigma / sqrt r) and y_c = t sin(phi - a_c) / sigma, the fields are co = sqrt G,
cx = sqrt(c) e^{i delta} y_c sqrt G, so on the x co-polar Ludwig-3 basis

    I = G (1 + c y_c^2),  Q3 = G (1 - c y_c^2),  U3 = 2 sqrt(c) y_c G cos(delta),  V = -2 sqrt(c) y_c G sin(delta)

(V = 2 Im(co cx*)), and the local Q + iU = e^{-2 i phi} (Q3 + iU3); a y co-polar reading flips Q3, U3.
Everything below is written out here, not taken from the beams package.
"""
import numpy as np
import pytest

from gsc_harmonic.beams.analytic import PolarizedGaussianPattern, SchematicPattern

DEG = np.pi / 180.0


def _closed_form(t, phi, fwhm, r, psi0, c, delta, axis, copol):
    sigma = fwhm / np.sqrt(8 * np.log(2))
    sa, sb = sigma * np.sqrt(r), sigma / np.sqrt(r)
    g = np.exp(-0.5 * ((t * np.cos(phi - psi0) / sa) ** 2 + (t * np.sin(phi - psi0) / sb) ** 2))
    yc = t * np.sin(phi - axis) / sigma
    i = g * (1 + c * yc**2)
    sign = 1.0 if copol == "x" else -1.0
    q3 = sign * g * (1 - c * yc**2)
    u3 = sign * 2 * np.sqrt(c) * yc * g * np.cos(delta)
    v = -2 * np.sqrt(c) * yc * g * np.sin(delta)
    p = np.exp(-2j * phi) * (q3 + 1j * u3)
    return np.stack([i, p.real, p.imag, v])


@pytest.mark.parametrize("copol", ["x", "y"])
def test_polarized_gaussian_stokes_are_the_closed_form(copol):
    rng = np.random.default_rng(21)
    args = dict(fwhm=2.0 * DEG, r=1.4, psi0=0.3, c=0.25, delta=0.9, axis=0.6)
    pat = PolarizedGaussianPattern(args["fwhm"], args["r"], args["psi0"], cross_level=args["c"],
                                   cross_phase_rad=args["delta"], cross_axis_rad=args["axis"], copol=copol)
    t = rng.uniform(0, 4 * DEG, 400)
    phi = rng.uniform(0, 2 * np.pi, 400)
    got = pat.stokes(t, phi)
    want = _closed_form(t, phi, copol=copol, **args)
    # two evaluations of the same exponentials and trigonometric functions: 1e-13 of the peak I (~1)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)
    np.testing.assert_allclose(pat.power(t, phi), want[0], rtol=0, atol=1e-13)
    assert np.max(np.abs(want[3])) > 0.05 and np.max(np.abs(want[2])) > 0.05  # V and U really present
    # the fields themselves: |co|^2 + |cx|^2 = J and the phase of cx relative to co is delta (sign of y_c)
    co, cx = pat.fields(t, phi)
    np.testing.assert_allclose(np.abs(co) ** 2 + np.abs(cx) ** 2, want[0], rtol=0, atol=1e-13)
    yc = t * np.sin(phi - args["axis"])
    lit = np.abs(yc) > 1e-3 * DEG
    np.testing.assert_allclose(np.angle(cx[lit] * np.conj(co[lit]) * np.sign(yc[lit])), args["delta"], atol=1e-12)


def test_analytic_pattern_parameter_bounds():
    SchematicPattern(ring_theta_rad=0.0)
    SchematicPattern(ring_theta_rad=np.pi)  # the closed interval [0, pi]
    for bad in (-1e-3, np.pi + 1e-3):
        with pytest.raises(ValueError, match="ring_theta_rad"):
            SchematicPattern(ring_theta_rad=bad)
    PolarizedGaussianPattern(1 * DEG, cross_level=0.0)
    for bad in (-1e-6, np.inf, np.nan):
        with pytest.raises(ValueError, match="cross_level"):
            PolarizedGaussianPattern(1 * DEG, cross_level=bad)
    with pytest.raises(ValueError, match="copol"):
        PolarizedGaussianPattern(1 * DEG, copol="z")
