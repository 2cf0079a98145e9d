"""Radiometer noise generators (paper Sect. 5.1): spectra, normalisation, circle averages.

Statistical tolerances: a periodogram bin of Gaussian noise is chi^2_2 / 2
distributed (relative std 1), so the mean of N independent bins has relative
std 1 / sqrt(N); checks are at 5 such sigmas (seeded, so deterministic).  With
a periodic Hann taper neighbouring bins are correlated (|rho|^2 = 4/9 at one
bin, 1/36 at two), so the mean of w adjacent bins has relative variance
(1 + 2 (4/9 + 1/36)) / w = 1.944 / w.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import curve_fit

from gsc_harmonic.systematics.noise import (
    PAPER_ERA,
    PLANCK_2015_30GHZ,
    OneOverFStream,
    RadiometerNoise,
    circle_noise,
    one_over_f_noise,
    white_noise,
)
from gsc_harmonic.units import rj_over_cmb

N_SIGMA = 5.0


def _periodograms(x: np.ndarray, fsample: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided periodogram 2 |X_k|^2 / (n f_s) (K^2/Hz) of each row, without DC and Nyquist."""
    n = x.shape[-1]
    f = np.fft.rfftfreq(n, 1.0 / fsample)[1:n // 2]
    return f, 2.0 * np.abs(np.fft.rfft(x, axis=-1)[..., 1:n // 2]) ** 2 / (n * fsample)


def _binned(ratio: np.ndarray, width: int) -> np.ndarray:
    m = ratio.size // width
    return ratio[: m * width].reshape(m, width).mean(axis=1)


def test_presets_and_units():
    # Planck 2015 LFI 30 GHz (PLA "Summary LFI" table, Planck Collaboration II 2016), in K_RJ.
    assert PLANCK_2015_30GHZ.f_knee == pytest.approx(0.1141)
    assert PLANCK_2015_30GHZ.slope == pytest.approx(-0.92)
    assert rj_over_cmb(28.4) == pytest.approx(0.9794, abs=1e-4)
    assert PLANCK_2015_30GHZ.net == pytest.approx(148.1e-6 * 0.9794, rel=1e-4)
    # Maino et al. (1999) Sect. 2: f_k = 0.046 Hz at 30 GHz, beta = 1.
    assert PAPER_ERA.f_knee == pytest.approx(0.046) and PAPER_ERA.gamma == 1.0
    nz = RadiometerNoise.from_sigma(3e-3, 32.5, 0.1, -1.0)
    assert nz.sigma(32.5) == pytest.approx(3e-3)
    assert nz.psd(1e6) == pytest.approx(2 * nz.net ** 2, rel=1e-6)   # white level 2 NET^2
    assert nz.psd(0.1) == pytest.approx(4 * nz.net ** 2)              # P(f_knee) = 2 x white
    for bad in ({"net": 0.0, "f_knee": 0.1}, {"net": 1e-4, "f_knee": -1.0},
                {"net": 1e-4, "f_knee": 0.1, "slope": 0.5}):
        with pytest.raises(ValueError):
            RadiometerNoise(**bad)


def test_white_noise_sigma_and_reproducibility(rng):
    x = white_noise(200_000, 2.5e-3, rng)
    # sample std of n Gaussians: relative error 1/sqrt(2n) = 0.16 %
    assert x.std() == pytest.approx(2.5e-3, rel=N_SIGMA / np.sqrt(2 * x.size))
    a = white_noise(1000, 1.0, np.random.default_rng(42))
    b = white_noise(1000, 1.0, np.random.default_rng(42))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, white_noise(1000, 1.0, np.random.default_rng(43)))


def test_one_over_f_reproducible_and_white_limit():
    nz = PAPER_ERA
    a = one_over_f_noise(4096, 3.0, nz, np.random.default_rng(7))
    b = one_over_f_noise(4096, 3.0, nz, np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    # f_knee = 0: exactly sigma times the same unit normals.
    w = one_over_f_noise(4096, 3.0, nz.white_only(), np.random.default_rng(7))
    np.testing.assert_allclose(w, nz.sigma(3.0) * np.random.default_rng(7).standard_normal(4096))


@pytest.mark.parametrize("noise", [PAPER_ERA, PLANCK_2015_30GHZ,
                                   RadiometerNoise(1e-4, 0.5, -1.7, "steep")])
def test_one_over_f_psd_matches_model(noise, rng):
    n, fs, n_avg, width = 4096, 10.0, 200, 16
    x = np.stack([one_over_f_noise(n, fs, noise, rng) for _ in range(n_avg)])
    f, pgram = _periodograms(x, fs)
    ratio = _binned(pgram.mean(axis=0) / noise.psd(f, f_min=fs / n), width)
    tol = N_SIGMA / np.sqrt(n_avg * width)
    assert np.max(np.abs(ratio - 1.0)) < tol
    # Fit knee and slope back (white level fixed at 2 NET^2), the model averaged over
    # the same frequency bins as the data:
    def model(_, f_knee, slope):
        return np.log(_binned(2 * noise.net ** 2 * (1 + (f / f_knee) ** slope), width))
    pb = _binned(pgram.mean(axis=0), width)
    fb = np.arange(pb.size)
    (fk_fit, sl_fit), cov = curve_fit(model, fb, np.log(pb), p0=(0.05, -1.0),
                                      sigma=np.full(fb.size, 1 / np.sqrt(n_avg * width)),
                                      absolute_sigma=True)
    err = np.sqrt(np.diag(cov))
    assert abs(fk_fit - noise.f_knee) < N_SIGMA * err[0]
    assert abs(sl_fit - noise.slope) < N_SIGMA * err[1]


def test_stream_bank_fits_model():
    for noise in (PAPER_ERA, PLANCK_2015_30GHZ):
        s = OneOverFStream(noise, 3.0, 1.0 / 3.15e7, np.random.default_rng(0))
        assert s.max_rel_error < 0.015          # 1.5 % of the total PSD on [10 f_min, f_s/2]
        f = np.logspace(np.log10(10 / 3.15e7), np.log10(1.5), 200)
        total = noise.psd(f)
        assert np.max(np.abs((s.psd(f) + 2 * noise.net ** 2) / total - 1)) < 0.015


def test_stream_psd_and_chunk_continuity(rng):
    """Realisations built from two chunks each have the bank's exact expected periodogram."""
    noise, fs, n, n_avg, width = PAPER_ERA, 3.0, 2048, 150, 16
    fmin = 1e-3
    x = np.empty((n_avg, n))
    stream = OneOverFStream(noise, fs, fmin, rng)
    for r in range(n_avg):
        stream.skip(1e3 / fmin)               # decorrelate realisations (exact OU law)
        x[r, : n // 2] = stream.generate(n // 2)
        x[r, n // 2:] = stream.generate(n // 2)
    f, pgram = _periodograms(x, fs)
    # Expected rectangular-window periodogram from the bank's autocovariance c(tau):
    # E I(f) = (2 / f_s) sum_tau (1 - |tau|/n) c(tau) cos(2 pi f tau / f_s).
    tau = np.arange(n)
    c = stream.autocovariance(tau) * (1 - tau / n)
    c[1:] *= 2.0
    expected = (2.0 / fs) * np.cos(2 * np.pi * np.outer(f, tau) / fs) @ c
    ratio = _binned(pgram.mean(axis=0) / expected, width)
    assert np.max(np.abs(ratio - 1.0)) < N_SIGMA / np.sqrt(n_avg * width)


def test_stream_skip_is_exact(rng):
    """Covariance across a gap equals the bank autocovariance at the gap's lag."""
    noise, fs, fmin = RadiometerNoise(1e-3, 0.2, -1.0), 3.0, 1e-2
    stream = OneOverFStream(noise, fs, fmin, rng)
    lag = 40                                     # samples between the two draws
    pairs = np.empty((4000, 2))
    for r in range(pairs.shape[0]):
        stream.skip(1e3 / fmin)
        pairs[r, 0] = stream.generate(1)[0]
        stream.skip((lag - 1) / fs)
        pairs[r, 1] = stream.generate(1)[0]
    c0, cl = stream.autocovariance([0, lag])
    cov = np.mean(pairs[:, 0] * pairs[:, 1])
    # std of a product-mean of correlated Gaussians: sqrt((c0^2 + cl^2) / R)
    assert abs(cov - cl) < N_SIGMA * np.sqrt((c0 ** 2 + cl ** 2) / pairs.shape[0])
    assert np.var(pairs) == pytest.approx(c0, rel=N_SIGMA * np.sqrt(2 / pairs.size))


@pytest.mark.parametrize("method", ["fft", "stream"])
def test_circle_white_noise_is_sigma_over_sqrt_spins(method, rng):
    n_spin, n_samp, spin, dwell = 40, 90, 60.0, 3600.0          # 60 spins per ring
    nz = PAPER_ERA.white_only()
    out = circle_noise(n_spin, n_samp, spin, dwell, nz, rng, ring_spacing_s=5000.0, method=method)
    assert out.shape == (n_spin, n_samp)
    expected = nz.sigma(n_samp / spin) / np.sqrt(dwell / spin)
    assert out.std() == pytest.approx(expected, rel=N_SIGMA / np.sqrt(2 * out.size))


def _block_mean_var(c: np.ndarray, length: int) -> float:
    """Variance of the mean of ``length`` consecutive samples from autocovariance c(tau)."""
    tau = np.arange(length)
    w = (length - tau).astype(float)
    w[1:] *= 2.0
    return float(w @ c[:length]) / length ** 2


def test_circle_noise_fft_and_stream_both_have_the_model_psd():
    """With one spin per ring and no gaps a scan's circles are one continuous stream:
    both methods' periodograms match the analytic P(f) = 2 NET^2 [1 + f_knee / max(f, f_min)],
    and each other, in octave bands from 10 f_min (where the AR(1) bank is fitted) to Nyquist.
    """
    n_spin, n_samp, spin = 16, 256, 60.0
    fs, n = n_samp / spin, n_spin * n_samp
    nz = RadiometerNoise(2e-4, 0.5, -1.0)           # knee at DFT bin 480 of 2048: 1/f dominates 5 octaves
    f_min = fs / n                                  # circle_noise's default: 1 / duration
    reps = 120
    window = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)       # periodic Hann
    f = np.fft.rfftfreq(n, 1.0 / fs)
    model = nz.psd(f, f_min=f_min)
    bands = [(10 * 2 ** i, min(20 * 2 ** i, n // 2)) for i in range(8)]
    mean_ratio = {}
    for method in ("fft", "stream"):
        rng = np.random.default_rng(5)
        x = np.stack([circle_noise(n_spin, n_samp, spin, spin, nz, rng, method=method).ravel()
                      for _ in range(reps)])
        pgram = 2.0 * np.abs(np.fft.rfft(x * window, axis=-1)) ** 2 / (fs * np.sum(window ** 2))
        ratio = pgram.mean(axis=0) / model
        mean_ratio[method] = np.array([ratio[lo:hi].mean() for lo, hi in bands])
    width = np.array([hi - lo for lo, hi in bands])
    stat = np.sqrt(1.944 / (reps * width))
    # model error: the Hann main lobe averages P over +-1 bin, a bias 1/(3 k^2) <= 0.4 % for 1/f at k >= 10;
    # the stream's AR(1) bank states its own worst error against the model above 10 f_min
    bank_err = OneOverFStream(nz, fs, f_min, np.random.default_rng(0)).max_rel_error
    assert bank_err < 0.05
    np.testing.assert_array_less(np.abs(mean_ratio["fft"] - 1), N_SIGMA * stat + 0.004)
    np.testing.assert_array_less(np.abs(mean_ratio["stream"] - 1), N_SIGMA * stat + 0.004 + bank_err)
    np.testing.assert_array_less(np.abs(mean_ratio["fft"] / mean_ratio["stream"] - 1),
                                 N_SIGMA * np.sqrt(2) * stat + bank_err)


def _ar1_replay(n_spin, n_samp, n_spins, chunk_spins, noise, fs, f_min, rng):
    """circle_noise(method="stream") rebuilt from its documented draws with a plain AR(1) recursion.

    Draw order: the white part (n_spin, n_samp); the bank's initial state (one normal per pole);
    then per ring and per chunk of ``chunk_spins`` spins, for each pole of non-zero weight, the
    chunk's normals; y_t = phi y_(t-1) + sqrt(v (1 - phi^2)) xi_t, the state carried on.
    """
    white = noise.sigma(fs) / np.sqrt(n_spins) * rng.standard_normal((n_spin, n_samp))
    bank = OneOverFStream(noise, fs, f_min, np.random.default_rng(0))   # its poles and weights only
    phi, var = bank.phi, bank.var
    state = np.sqrt(var) * rng.standard_normal(var.size)
    out = white.copy()
    for i in range(n_spin):
        acc, done = np.zeros(n_samp), 0
        while done < n_spins:
            m = min(chunk_spins, n_spins - done)
            for k in np.flatnonzero(var):
                xi = rng.standard_normal(m * n_samp)
                y = np.empty(m * n_samp)
                prev = state[k]
                for t in range(y.size):
                    prev = y[t] = phi[k] * prev + np.sqrt(var[k] * (1 - phi[k] ** 2)) * xi[t]
                state[k] = prev
                acc += y.reshape(m, n_samp).sum(axis=0)
            done += m
        out[i] += acc / n_spins
    return out


def test_circle_noise_stream_chunks_continue_exactly():
    """Chunking (whole spins) changes which normals feed which pole, not the process: each
    chunking equals its own plain-recursion replay to rounding, so the state crosses every
    chunk boundary exactly (1 spin a chunk, 2 spins with a remainder of 1, the whole ring).

    The same seed with another chunking gives other samples (the bank draws each pole's
    normals chunk by chunk), with the same law: the ring-offset test below runs both chunkings.
    """
    n_spin, n_samp, spin, n_spins = 3, 8, 60.0, 5
    fs = n_samp / spin
    nz = RadiometerNoise(2e-4, 0.1, -1.0)
    f_min = 1.0 / (n_spin * n_spins * spin)
    outs = {}
    for chunk_spins in (1, 2, 10):
        outs[chunk_spins] = circle_noise(n_spin, n_samp, spin, n_spins * spin, nz, np.random.default_rng(21),
                                         method="stream", chunk_samples=chunk_spins * n_samp)
        replay = _ar1_replay(n_spin, n_samp, n_spins, chunk_spins, nz, fs, f_min, np.random.default_rng(21))
        # lfilter and the loop round differently: 1e-12 of the rms
        np.testing.assert_allclose(outs[chunk_spins], replay, rtol=0, atol=1e-12 * np.std(replay))
    assert not np.array_equal(outs[1], outs[10])


@pytest.mark.parametrize("method,chunk_spins", [("fft", None), ("stream", None), ("stream", 4)])
def test_circle_noise_ring_offsets_match_theory(method, chunk_spins):
    """The per-ring mean (the stripe offset) has the variance the spectrum predicts."""
    n_spin, n_samp, spin, dwell, spacing = 3, 20, 60.0, 600.0, 900.0   # 10 spins, 5 min gaps
    fs = n_samp / spin
    nz = RadiometerNoise(2e-4, 0.1, -1.0)
    fmin = 1e-4
    length = int(dwell / spin) * n_samp
    rng = np.random.default_rng(11)
    reps = 600
    chunk = {} if chunk_spins is None else {"chunk_samples": chunk_spins * n_samp}
    means = np.array([circle_noise(n_spin, n_samp, spin, dwell, nz, rng, ring_spacing_s=spacing,
                                   f_min=fmin, method=method, **chunk).mean(axis=1) for _ in range(reps)])
    if method == "fft":
        n_line = n_spin * length + (n_spin - 1) * round((spacing - dwell) * fs)
        m = 2 * n_line
        g2 = nz.sigma(fs) ** 2 * (1 + nz._red(np.fft.rfftfreq(m, 1 / fs), fmin))
        c = np.fft.irfft(g2, n=m)
    else:
        s = OneOverFStream(nz, fs, fmin, np.random.default_rng(0))
        c = s.autocovariance(np.arange(length))
        c[0] += nz.sigma(fs) ** 2
    expected = _block_mean_var(c, length)
    measured = means.var(axis=0).mean()        # three rings, each over `reps` realisations
    # variance estimate: relative std sqrt(2 / reps) per ring; rings correlated -> use one ring's
    assert measured == pytest.approx(expected, rel=N_SIGMA * np.sqrt(2.0 / reps))
    # 1/f makes the offsets far larger than white noise alone would
    assert expected > 3 * nz.sigma(fs) ** 2 / length


def test_circle_noise_methods_agree_and_validate(rng):
    nz = PAPER_ERA
    with pytest.raises(ValueError):
        circle_noise(4, 10, 60.0, 90.0, nz, rng)                  # not whole spins
    with pytest.raises(ValueError):
        circle_noise(4, 10, 60.0, 120.0, nz, rng, ring_spacing_s=60.0)
    with pytest.raises(ValueError):
        circle_noise(4, 10, 60.0, 120.0, nz, rng, method="bogus")
    a = circle_noise(5, 12, 60.0, 120.0, nz, np.random.default_rng(3), method="auto")
    b = circle_noise(5, 12, 60.0, 120.0, nz, np.random.default_rng(3), method="fft")
    np.testing.assert_array_equal(a, b)                            # small -> auto is fft
    c = circle_noise(5, 12, 60.0, 120.0, nz, np.random.default_rng(3), method="auto",
                     max_fft_samples=10)
    d = circle_noise(5, 12, 60.0, 120.0, nz, np.random.default_rng(3), method="stream",
                     chunk_samples=12)
    e = circle_noise(5, 12, 60.0, 120.0, nz, np.random.default_rng(3), method="stream")
    np.testing.assert_array_equal(c, e)                            # large -> auto is stream
    assert d.shape == e.shape  # d (one spin a chunk) by value: test_circle_noise_stream_chunks_continue_exactly


def test_one_over_f_filter_is_the_model_amplitude_at_every_frequency():
    """The generator is irfft(rfft(w) g): with w replayed from the same seed, rfft(out) / rfft(w) is the gain
    g(f_k) = sigma sqrt(1 + (f_knee / max(f_k, f_min))^gamma) at every DFT frequency, the mean (f = 0) included,
    with the default f_min = f_s / n (the lowest non-zero DFT frequency, so g(0) = g(f_1))."""
    n, fs = 1000, 3.0
    nz = RadiometerNoise(2e-4, 0.3, -1.7)
    out = one_over_f_noise(n, fs, nz, np.random.default_rng(9))
    w = np.random.default_rng(9).standard_normal(n)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    gain = nz.sigma(fs) * np.sqrt(1.0 + (nz.f_knee / np.maximum(f, fs / n)) ** nz.gamma)
    # two FFTs of 1000 points: relative rounding ~1e-13
    np.testing.assert_allclose(np.fft.rfft(out) / np.fft.rfft(w), gain, rtol=1e-10, atol=0)
    assert gain[0] == gain[1]


def test_noise_parameter_boundaries():
    """The documented closed ends: slope -3 is allowed ([-3, 0)); f_min must lie strictly below Nyquist and f_s / 20."""
    assert RadiometerNoise(1e-4, 0.1, -3.0).gamma == 3.0
    with pytest.raises(ValueError, match="slope"):
        RadiometerNoise(1e-4, 0.1, -3.0001)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="Nyquist"):
        OneOverFStream(PAPER_ERA, 4.0, 2.0, rng)
    # the fit is checked on [10 f_min, f_s / 2]: f_min = f_s / 20 leaves that band empty and is refused
    # by name (it used to fail inside numpy: "zero-size array to reduction operation maximum")
    with pytest.raises(ValueError, match=r"f_min = 0\.2 Hz.*f_s / 20 = 0\.2 Hz"):
        OneOverFStream(PAPER_ERA, 4.0, 0.2, rng)
    # just inside: a fit whose error is the documented ~1 % (slope -1, 4 poles per decade; measured 0.2 %)
    assert OneOverFStream(PAPER_ERA, 4.0, 0.19, rng).max_rel_error < 0.02


def test_circle_noise_fft_is_the_documented_timeline_with_gaps():
    """method="fft": one stream of 2 n_line samples (gaps as whole samples, padded against wrap-around), its first
    n_line kept, ring i starting at sample i (n_spins n_samples + gap), averaged over its spins at equal phase."""
    n_spin, n_samp, spin, dwell, spacing = 4, 6, 60.0, 180.0, 250.0     # 3 spins per ring, 70 s gaps
    fs = n_samp / spin
    nz = RadiometerNoise(2e-4, 0.1, -1.0)
    out = circle_noise(n_spin, n_samp, spin, dwell, nz, np.random.default_rng(4), ring_spacing_s=spacing,
                       method="fft")
    per_ring, gap = 3 * n_samp, round((spacing - dwell) * fs)
    n_line = n_spin * per_ring + (n_spin - 1) * gap
    f_min = 1.0 / ((n_spin - 1) * spacing + dwell)                     # default: 1 / (first start to last end)
    line = one_over_f_noise(2 * n_line, fs, nz, np.random.default_rng(4), f_min=f_min)
    expected = np.stack([line[i * (per_ring + gap):i * (per_ring + gap) + per_ring].reshape(3, n_samp).mean(axis=0)
                         for i in range(n_spin)])
    # the same operations in the same order: equal to rounding
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-15 * np.abs(expected).max())


def test_circle_noise_stream_bridges_gaps_by_the_ar1_law():
    """method="stream" with gaps: between rings each pole's state moves by the exact m-step AR(1) law,
    s -> phi^m s + sqrt(v (1 - phi^(2m))) xi (one normal per pole, m = gap f_s samples), as generating and
    discarding m samples would: replayed with a plain recursion from the documented draw order."""
    n_spin, n_samp, spin, n_spins, gap_s = 3, 8, 60.0, 2, 37.5          # gap = 5 samples
    fs = n_samp / spin
    dwell = n_spins * spin
    nz = RadiometerNoise(2e-4, 0.1, -1.0)
    f_min = 1.0 / ((n_spin - 1) * (dwell + gap_s) + dwell)
    out = circle_noise(n_spin, n_samp, spin, dwell, nz, np.random.default_rng(8), ring_spacing_s=dwell + gap_s,
                       method="stream")
    rng = np.random.default_rng(8)
    expected = nz.sigma(fs) / np.sqrt(n_spins) * rng.standard_normal((n_spin, n_samp))
    bank = OneOverFStream(nz, fs, f_min, np.random.default_rng(0))    # its poles and weights only
    phi, var = bank.phi, bank.var
    state = np.sqrt(var) * rng.standard_normal(var.size)
    m = gap_s * fs
    for i in range(n_spin):
        if i > 0:
            state = phi ** m * state + np.sqrt(var * (1.0 - phi ** (2 * m))) * rng.standard_normal(var.size)
        acc = np.zeros(n_samp)
        for k in np.flatnonzero(var):
            xi = rng.standard_normal(n_spins * n_samp)
            y = np.empty(xi.size)
            prev = state[k]
            for t in range(y.size):
                prev = y[t] = phi[k] * prev + np.sqrt(var[k] * (1 - phi[k] ** 2)) * xi[t]
            state[k] = prev
            acc += y.reshape(n_spins, n_samp).sum(axis=0)
        expected[i] += acc / n_spins
    # lfilter and the loop round differently: 1e-12 of the rms
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12 * np.std(expected))
