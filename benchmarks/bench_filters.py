"""ilc_update on 10^6 samples with 1000 taps, beside scipy.signal doing the same work
(correlate via fftconvolve + filtfilt) in the same run.

python -m pytest benchmarks/bench_filters.py --benchmark-only
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as ss

import ilcrot

N, TAPS, FS, CUTOFF = 1_000_000, 1000, 1000.0, 20.0


@pytest.fixture(scope="module")
def signals():
    rng = np.random.default_rng(0)
    u = np.sin(np.arange(N) * 1e-3)
    e = rng.normal(size=N)
    h = np.exp(-np.arange(TAPS) / 100.0) / 100.0
    return u, e, h


def scipy_update(u, e, h):
    f = ss.fftconvolve(e, h[::-1], mode="full")[TAPS - 1 : TAPS - 1 + N]
    return ss.filtfilt(*ss.butter(2, CUTOFF, fs=FS), u + f)


def test_same_result(signals) -> None:
    u, e, h = signals
    got = ilcrot.ilc_update(u, e, h, cutoff_hz=CUTOFF, fs_hz=FS)
    np.testing.assert_allclose(got, scipy_update(u, e, h), atol=1e-9)


@pytest.mark.benchmark(group="ilc_update 1e6 x 1000 taps")
def test_ilcrot_ilc_update(benchmark, signals) -> None:
    u, e, h = signals
    benchmark(ilcrot.ilc_update, u, e, h, cutoff_hz=CUTOFF, fs_hz=FS)


@pytest.mark.benchmark(group="ilc_update 1e6 x 1000 taps")
def test_scipy_fftconvolve_filtfilt(benchmark, signals) -> None:
    u, e, h = signals
    benchmark(scipy_update, u, e, h)


@pytest.mark.benchmark(group="phase_only 1e6 x 1000 taps")
def test_ilcrot_phase_only(benchmark, signals) -> None:
    _, e, h = signals
    benchmark(ilcrot.phase_only_filter, e, h)


@pytest.mark.benchmark(group="phase_only 1e6 x 1000 taps")
def test_scipy_correlate(benchmark, signals) -> None:
    _, e, h = signals
    benchmark(ss.correlate, np.concatenate([e, np.zeros(TAPS - 1)]), h, mode="valid")


@pytest.mark.benchmark(group="zero_phase 1e6")
def test_ilcrot_zero_phase(benchmark, signals) -> None:
    u, _, _ = signals
    benchmark(ilcrot.zero_phase_lowpass, u, CUTOFF, FS)


@pytest.mark.benchmark(group="zero_phase 1e6")
def test_scipy_filtfilt(benchmark, signals) -> None:
    u, _, _ = signals
    b, a = ss.butter(2, CUTOFF, fs=FS)
    benchmark(ss.filtfilt, b, a, u)
