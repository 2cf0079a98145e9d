"""The engine's heap trim limit: repeated interpol calls reuse freed heap instead of faulting it in anew."""
import platform
import subprocess
import sys

import healpy as hp
import numpy as np
import pytest

import gsc_harmonic.convolve.harmonic as harmonic
from gsc_harmonic.beams.analytic import GaussianPattern
from gsc_harmonic.beams.regions import Region
from gsc_harmonic.convolve.harmonic import HEAP_TRIM_GIB, HarmonicEngine, HarmonicSettings
from gsc_harmonic.sky.base import Sky

# a fresh interpreter: the limit is process-wide, and this one's allocator history is the suite's
_CHILD = """
import resource, sys
import healpy as hp, numpy as np
from gsc_harmonic.beams.analytic import GaussianPattern
from gsc_harmonic.beams.regions import Region
from gsc_harmonic.convolve.harmonic import HarmonicEngine, HarmonicSettings
from gsc_harmonic.sky.base import Sky
kw = {} if sys.argv[1] == "default" else {"heap_trim_gib": float(sys.argv[1])}
rng = np.random.default_rng(1)
sky = Sky(alm=rng.normal(size=hp.Alm.getsize(32)) + 0j)
eng = HarmonicEngine(sky, [Region("all", GaussianPattern(np.radians(20.0)), 0.0, np.pi)],
                     HarmonicSettings(32, 4, 1e-3, nthreads=2), **kw)
n = 1_000_000
ptg = np.stack([rng.uniform(0, np.pi, n), rng.uniform(0, 2 * np.pi, n), rng.uniform(-np.pi, np.pi, n)], -1)
eng.convolve_pointing(ptg, check=False)  # the first call's arrays are new either way
f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(4):
    eng.convolve_pointing(ptg, check=False)
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0) / (4 * n))
"""


def _faults_per_sample(arg: str) -> float:
    out = subprocess.run([sys.executable, "-c", _CHILD, arg], capture_output=True, text=True, check=True)
    return float(out.stdout.split()[-1])


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="the heap trim limit is glibc's (M_TRIM_THRESHOLD)")
def test_repeated_calls_fault_no_pages_in_with_the_engines_limit():
    # Measured (2026-12-17, this VM): the default gave 0 minor faults per sample on the calls after the
    # first; a limit of 0 GiB returns the freed heap at every free, and each call faulted 2.4e-3 pages per
    # sample back in (its output and index arrays, ~12 bytes per sample, in 4 KiB pages: ~3e-3).
    # Thresholds: under 1e-4 (a twenty-fourth of that) and over 1e-3 (2.4x below it); the counts are
    # the allocator's, not the machine's load.  At this small engine the C library's own default
    # (heap_trim_gib=None) faults none either (at the preset's configured lmax / kmax it faults every
    # call: validate/benchmark_heap_trim.py), so that the engine sets its limit at all is checked by
    # test_engine_passes_its_limit_on_and_none_leaves_the_allocator, not here.
    kept = _faults_per_sample("default")
    returned = _faults_per_sample("0")
    assert kept < 1e-4, kept
    assert returned > 1e-3, returned  # the measurement sees the faults, and the limit reaches the allocator


def _tiny_engine(**kw) -> HarmonicEngine:
    rng = np.random.default_rng(3)
    sky = Sky(alm=rng.normal(size=hp.Alm.getsize(8)) + 0j)
    return HarmonicEngine(sky, [Region("all", GaussianPattern(np.radians(30.0)), 0.0, np.pi)],
                          HarmonicSettings(8, 2, 1e-3, nthreads=1), **kw)


def test_engine_passes_its_limit_on_and_none_leaves_the_allocator(monkeypatch):
    calls = []
    monkeypatch.setattr(harmonic, "keep_freed_heap", lambda gbytes=HEAP_TRIM_GIB: calls.append(gbytes) or True)
    _tiny_engine()
    _tiny_engine(heap_trim_gib=0.25)
    _tiny_engine(heap_trim_gib=None)
    assert calls == [HEAP_TRIM_GIB, 0.25]


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_engine_refuses_a_bad_limit(bad):
    with pytest.raises(ValueError, match="heap_trim_gib"):
        _tiny_engine(heap_trim_gib=bad)
