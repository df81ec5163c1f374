"""The dynamic ILC filters agree with scipy.signal and with their definitions."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as ss
from hypothesis import given, settings
from hypothesis import strategies as st

import ilcrot

SETTINGS = settings(max_examples=40, derandomize=True, deadline=None)


def _reference_correlation(e: np.ndarray, h: np.ndarray) -> np.ndarray:
    n = e.shape[-1]
    return np.array([np.dot(h[: n - k], e[k : k + len(h)]) for k in range(n)])


@SETTINGS
@given(n=st.integers(10, 400), order=st.integers(1, 6), frac=st.floats(0.02, 0.45),
       seed=st.integers(0, 2**31), rows=st.integers(1, 3))
def test_zero_phase_lowpass_matches_scipy_filtfilt(n, order, frac, seed, rows) -> None:
    fs = 1000.0
    cutoff = frac * fs
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(rows, n)).cumsum(axis=1)
    if n <= 3 * (order + 1):
        with pytest.raises(ValueError, match="x"):
            ilcrot.zero_phase_lowpass(x, cutoff, fs, order)
        return
    expected = ss.filtfilt(*ss.butter(order, cutoff, fs=fs), x)
    got = ilcrot.zero_phase_lowpass(x, cutoff, fs, order)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(x).max())


def test_zero_phase_lowpass_takes_non_contiguous_and_integer_input() -> None:
    x = np.arange(600, dtype=np.int64).reshape(2, 300) ** 2
    view = np.asfortranarray(x.astype(float))[:, ::2]
    expected = ss.filtfilt(*ss.butter(2, 30.0, fs=1000.0), view)
    np.testing.assert_allclose(ilcrot.zero_phase_lowpass(view, 30.0, 1000.0), expected, rtol=1e-10)
    np.testing.assert_allclose(ilcrot.zero_phase_lowpass(x, 30.0, 1000.0),
                               ss.filtfilt(*ss.butter(2, 30.0, fs=1000.0), x), rtol=1e-10)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"cutoff_hz": 500.0}, "cutoff_hz"), ({"cutoff_hz": 0.0}, "cutoff_hz"),
     ({"cutoff_hz": 10.0, "order": 0}, "order"), ({"cutoff_hz": 10.0, "fs_hz": -1.0}, "fs_hz")],
)
def test_zero_phase_lowpass_bad_arguments_name_themselves(kwargs, name) -> None:
    args = {"cutoff_hz": 10.0, "fs_hz": 1000.0, "order": 2} | kwargs
    with pytest.raises(ValueError, match=name):
        ilcrot.zero_phase_lowpass(np.ones(100), **args)


@SETTINGS
@given(n=st.integers(1, 300), taps=st.integers(1, 80), seed=st.integers(0, 2**31),
       window=st.sampled_from([None, "blackmanharris"]))
def test_fir_from_step_is_the_windowed_difference(n, taps, seed, window) -> None:
    rng = np.random.default_rng(seed)
    g = rng.normal(size=n).cumsum()
    if taps > n:
        with pytest.raises(ValueError, match="taps"):
            ilcrot.fir_from_step(g, taps, window=window)
        return
    h = np.diff(g[:taps], prepend=0.0)
    if window:
        w = ss.windows.blackmanharris(2 * taps, sym=True)
        h = h * w[taps:] / w[taps]
    np.testing.assert_allclose(ilcrot.fir_from_step(g, taps, window=window), h,
                               rtol=1e-12, atol=1e-12 * np.abs(g).max())


def test_fir_from_step_rejects_an_unknown_window() -> None:
    with pytest.raises(ValueError, match="window"):
        ilcrot.fir_from_step(np.ones(10), 4, window="hann")


@SETTINGS
@given(n=st.integers(1, 500), taps=st.integers(1, 300), seed=st.integers(0, 2**31),
       rows=st.integers(1, 4), per_row=st.booleans())
def test_phase_only_filter_is_the_anticausal_correlation(n, taps, seed, rows, per_row) -> None:
    rng = np.random.default_rng(seed)
    e = rng.normal(size=(rows, n))
    h = rng.normal(size=(rows if per_row else 1, taps)) * 1e-3
    got = ilcrot.phase_only_filter(e, h if per_row else h[0])
    for i in range(rows):
        hi = h[i] if per_row else h[0]
        np.testing.assert_allclose(got[i], _reference_correlation(e[i], hi),
                                   rtol=1e-10, atol=1e-12 * np.abs(hi).sum() * np.abs(e).max())


def test_long_signals_take_the_fft_path_and_agree_with_scipy() -> None:
    rng = np.random.default_rng(7)
    e = rng.normal(size=20000)
    h = rng.normal(size=1000)
    expected = ss.correlate(np.concatenate([e, np.zeros(len(h) - 1)]), h, mode="valid")
    got = ilcrot.phase_only_filter(e, h)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(h).sum() * 5)


def test_one_update_with_gain_one_cancels_a_pure_delay() -> None:
    delay, n = 37, 2000
    t = np.arange(n) / 1000.0
    r = np.sin(2 * np.pi * 1.5 * t) * np.sin(np.pi * t / 2) ** 2
    h = np.zeros(60)
    h[delay] = 1.0

    def plant(u: np.ndarray) -> np.ndarray:
        return np.concatenate([np.zeros(delay), u[:-delay]])

    e = r - plant(r)
    u1 = ilcrot.ilc_update(r, e, h, gain=1.0)
    np.testing.assert_allclose(plant(u1)[delay:], r[delay:], atol=1e-12)


def test_ilc_update_is_q_of_the_corrected_command() -> None:
    rng = np.random.default_rng(3)
    u, e = rng.normal(size=(2, 4, 500))
    h = rng.normal(size=(4, 30))
    f = np.stack([_reference_correlation(e[i], h[i]) for i in range(4)])
    expected = ss.filtfilt(*ss.butter(3, 40.0, fs=1000.0), u + 0.7 * f)
    got = ilcrot.ilc_update(u, e, h, gain=0.7, cutoff_hz=40.0, fs_hz=1000.0, order=3)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-10)


def test_ilc_update_bad_inputs_name_the_argument() -> None:
    u = np.zeros((2, 100))
    with pytest.raises(ValueError, match="fs_hz"):
        ilcrot.ilc_update(u, u, np.ones(3), cutoff_hz=10.0)
    with pytest.raises(ValueError, match="e"):
        ilcrot.ilc_update(u, np.zeros((3, 100)), np.ones(3))
    with pytest.raises(ValueError, match="h"):
        ilcrot.ilc_update(u, u, np.ones((3, 4)))
    with pytest.raises(ValueError, match="h"):
        ilcrot.phase_only_filter(np.ones(10), np.ones(0))
    with pytest.raises(ValueError, match="e"):
        ilcrot.phase_only_filter(np.full(10, np.nan), np.ones(2))


def test_batched_update_of_non_contiguous_rows_matches_row_by_row() -> None:
    rng = np.random.default_rng(11)
    big = rng.normal(size=(8, 1200))
    u, e = big[::2, ::2], big[1::2, ::2]  # strided views, shape (4, 600)
    h = np.asfortranarray(rng.normal(size=(4, 50)))
    got = ilcrot.ilc_update(u, e, h, gain=0.5, cutoff_hz=25.0, fs_hz=1000.0)
    for i in range(4):
        row = ilcrot.ilc_update(np.ascontiguousarray(u[i]), np.ascontiguousarray(e[i]),
                                np.ascontiguousarray(h[i]), gain=0.5, cutoff_hz=25.0, fs_hz=1000.0)
        np.testing.assert_array_equal(got[i], row)


def test_norm_optimal_step_inverts_a_delay_with_shrinkage() -> None:
    e = np.sin(np.arange(400) * 0.05)
    h = np.zeros(10)
    h[4] = 1.0
    du = ilcrot.norm_optimal_step(e, h, 0.01)
    np.testing.assert_allclose(du[:-4], e[4:] / 1.01, atol=1e-12)
    with pytest.raises(ValueError, match="rho"):
        ilcrot.norm_optimal_step(e, h, 0.0)
