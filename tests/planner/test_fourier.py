"""Fourier series and frequency split (planner.tasks.fourier, .split) against mathematics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from models.errors import InvalidRequestError
from planner.tasks import (
    DEFAULT_CUTOFF_HZ,
    FourierSeries,
    LowPassBand,
    fourier_series,
    frequency_split,
    gaussian_sigma,
    harmonic_cutoff,
    load_task,
)

# tolerances, one table
TOL = {
    "exact": 1e-12,  # identities that hold to rounding
    "fft_square": 1e-9,  # FFT (N = 65536) vs exact coefficients of the piecewise square [m]
    "sum": 1e-9,  # low + high == task
    "fd_rel": 1e-5,  # finite differences vs analytic derivatives (relative to peak)
    "gain": 1e-7,  # Gaussian low-pass gain vs exp(-2 pi^2 sigma^2 f^2) (measured 5e-9)
}


def paper_square(t: np.ndarray, k: float = 1.0, L: float = 5.0) -> np.ndarray:
    """Eqs. (18)-(19) written out as printed (with y(t) of eq. 19 completed)."""
    t = np.mod(t, 2 * L)
    x = np.select(
        [t <= L / 2, t <= L, t <= 3 * L / 2],
        [4 * k * t / L - k, k + 0 * t, 5 * k - 4 * k * t / L],
        -k + 0 * t,
    )
    y = np.select(
        [t <= L / 2, t <= L, t <= 3 * L / 2],
        [k + 0 * t, 3 * k - 4 * k * t / L, -k + 0 * t],
        4 * k * t / L - 7 * k,
    )
    return np.column_stack([x, y, np.zeros_like(t)])


def exact_square_coefficients(p1: int, k: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Corrected closed form: a_rx = -a_ry = 4k/(r pi)^2 (cos r pi - 1),
    b_rx = b_ry = -4k/(r pi)^2 sin(r pi / 2) (cos r pi - 1); a_0 = 0."""
    r = np.arange(1, p1 + 1)
    c = 4 * k / (r * np.pi) ** 2 * (np.cos(r * np.pi) - 1)
    a = np.column_stack([c, -c, 0 * c])
    bb = -c * np.sin(r * np.pi / 2)
    b = np.column_stack([bb, bb, 0 * c])
    return a, b


def finite_difference_check(curve, t: np.ndarray, h: float = 1e-4) -> list[float]:
    """Max relative error of derivatives 1..3 vs central differences of the one below."""
    errs = []
    for d in (1, 2, 3):
        fd = (curve.evaluate(t + h, d - 1) - curve.evaluate(t - h, d - 1)) / (2 * h)
        an = curve.evaluate(t, d)
        scale = max(np.abs(an).max(), 1e-12)
        errs.append(float(np.abs(fd - an).max() / scale))
    return errs


# ---------------------------------------------------------------------------- series


def test_fourier_series_recovers_trig_polynomial_exactly():
    P = 7.0
    a0 = np.array([0.5, -1.0])
    a = np.array([[1.0, 0.0], [0.0, 0.25], [0.3, -0.2]])
    b = np.array([[0.0, 2.0], [-0.5, 0.0], [0.1, 0.4]])
    truth = FourierSeries(P, a0, a, b)
    got = fourier_series(truth.position, P, 3, n_samples=64)
    assert np.abs(got.a0 - a0).max() < TOL["exact"]
    assert np.abs(got.a - a).max() < TOL["exact"]
    assert np.abs(got.b - b).max() < TOL["exact"]


def test_evaluate_derivatives_match_closed_form():
    P = 4.0
    w = 2 * np.pi / P
    s = FourierSeries(P, [0.0], [[0.0], [1.0]], [[2.0], [0.0]])  # 2 sin(wt) + cos(2wt)
    t = np.linspace(-3.0, 11.0, 57)
    expected = [
        2 * np.sin(w * t) + np.cos(2 * w * t),
        2 * w * np.cos(w * t) - 2 * w * np.sin(2 * w * t),
        -2 * w**2 * np.sin(w * t) - 4 * w**2 * np.cos(2 * w * t),
        -2 * w**3 * np.cos(w * t) + 8 * w**3 * np.sin(2 * w * t),
        2 * w**4 * np.sin(w * t) + 16 * w**4 * np.cos(2 * w * t),
    ]
    for d, e in enumerate(expected):
        assert np.abs(s.evaluate(t, d)[:, 0] - e).max() < 1e-12 * max(1.0, np.abs(e).max())
    # scalar input -> (1, m)
    assert s.position(0.5).shape == (1, 1)


def test_square_coefficients_match_corrected_closed_form():
    """FFT coefficients of eqs. 18-19 vs exact ones; the paper's printed a_r are right, its
    a_0 (= k) and b_r (factor 8, sign of b_ry) are not."""
    p1 = 30
    s = fourier_series(paper_square, 10.0, p1)
    a, b = exact_square_coefficients(p1)
    assert np.abs(s.a0).max() < TOL["fft_square"]  # mean of x(t) is 0, not k
    assert np.abs(s.a - a).max() < TOL["fft_square"]
    assert np.abs(s.b - b).max() < TOL["fft_square"]
    r = np.arange(1, p1 + 1)
    printed_a = 4 / (r * np.pi) ** 2 * (np.cos(r * np.pi) - 1)
    printed_b = 8 / (r * np.pi) ** 2 * np.sin(r * np.pi / 2) * (np.cos(r * np.pi) - 1)
    assert np.abs(s.a[:, 0] - printed_a).max() < TOL["fft_square"]
    assert abs(s.b[0, 0] - printed_b[0]) > 2.0  # printed b_1x = -16/pi^2, true +8/pi^2


def test_harmonics_partition_the_series():
    s = fourier_series(paper_square, 10.0, 30)
    t = np.linspace(0, 10, 1001)
    low, high = s.harmonics(0, 1), s.harmonics(2, 30)
    assert np.abs(low.position(t) + high.position(t) - s.position(t)).max() < TOL["exact"]
    assert np.all(high.a0 == 0.0) and np.all(low.a[1:] == 0.0) and np.all(high.a[:1] == 0.0)
    assert np.all(s.harmonics(1, 1).a0 == 0.0)
    assert np.all(s.harmonics(31, 40).amplitudes() == 0.0)
    with pytest.raises(InvalidRequestError) as e:
        s.harmonics(3, 2)
    assert e.value.field == "r_max"


def test_fourier_series_rejects_bad_input():
    with pytest.raises(InvalidRequestError) as e:
        fourier_series(paper_square, -1.0, 3)
    assert e.value.field == "period"
    with pytest.raises(InvalidRequestError) as e:
        fourier_series(paper_square, 10.0, 40, n_samples=64)
    assert e.value.field == "n_samples"
    with pytest.raises(InvalidRequestError) as e:
        fourier_series(lambda t: np.full((len(t), 3), np.nan), 10.0, 3, n_samples=64)
    assert e.value.field == "f"
    with pytest.raises(InvalidRequestError) as e:
        FourierSeries(1.0, [0.0, 0.0, 0.0], np.zeros((2, 3)), np.zeros((3, 3)))
    assert e.value.field == "b"


def test_harmonic_cutoff_from_bandwidth():
    assert harmonic_cutoff(10.0, 0.15) == 1  # paper: vehicle 0.15 Hz, P = 10 s -> r1 = 1
    assert harmonic_cutoff(10.0, 0.3) == 3
    assert harmonic_cutoff(10.0, 0.05) == 0


# ----------------------------------------------------------------- split, periodic


def test_square_split_sums_to_reference_and_low_band_is_first_harmonic():
    task = load_task("square").anchored([1.0, -2.0, 3.0])
    low, high = frequency_split(task)
    t = np.linspace(0, 10, 2001)
    for d in range(4):
        ref = task.evaluate(t, d)
        err = np.abs(low.evaluate(t, d) + high.evaluate(t, d) - ref).max()
        assert err < TOL["sum"] * max(1.0, np.abs(ref).max())
    # spectrum of the sampled bands: FFT over one period
    N = 1024
    ts = np.arange(N) * 10.0 / N
    spec_low = np.abs(np.fft.rfft(low.position(ts), axis=0)) / N
    spec_high = np.abs(np.fft.rfft(high.position(ts), axis=0)) / N
    amp1 = 0.5 * np.hypot(8 / np.pi**2, 8 / np.pi**2)  # |c_1| of the exact series
    assert np.abs(spec_low[1, :2] - amp1).max() < TOL["fft_square"]
    assert spec_low[2:].max() < 1e-12  # nothing above the first harmonic
    assert spec_high[:2].max() < 1e-12  # no mean, no first harmonic in the high band
    assert spec_high[3, 0] > 1e-3  # the third harmonic is there
    assert np.allclose(low.a0, task.origin + task.fourier.a0)


def test_split_r1_choice_and_circle():
    task = load_task("square")
    low, high = frequency_split(task, r1=3)
    assert np.all(low.a[3:] == 0.0) and np.all(high.a[:3] == 0.0)
    low0, _ = frequency_split(task, r1=0)
    assert np.all(low0.a == 0.0) and np.all(low0.b == 0.0)
    low, high = frequency_split(load_task("circle"))
    assert np.all(high.amplitudes() == 0.0)  # the circle is one harmonic: all in the low band
    with pytest.raises(InvalidRequestError) as e:
        frequency_split(task, r1=-1)
    assert e.value.field == "r1"


def test_ramped_square_split_bands_start_and_end_at_rest():
    task = load_task("square", ramp=2.5)
    low, high = frequency_split(task)
    t = task.time_grid(0.01)
    assert np.abs(low.position(t) + high.position(t) - task.position(t)).max() < TOL["sum"]
    ends = np.array([0.0, task.duration])
    for band in (low, high):
        for d in (1, 2, 3):
            assert np.abs(band.evaluate(ends, d)).max() < TOL["exact"]
    # the bands are the warped series bands
    s, *_ = task.time_warp.derivatives(t)
    assert np.abs(low.position(t) - task.fourier.harmonics(0, 1).position(s)).max() < 1e-12


# ------------------------------------------------------------- split, non-periodic


@pytest.mark.parametrize("name", ["line", "odin-depth-sway-surge"])
def test_lowpass_split_sums_and_joins_task_at_ends(name):
    task = load_task(name).anchored([10.0, 20.0, 30.0])
    low, high = frequency_split(task)
    assert isinstance(low, LowPassBand) and low.cutoff_hz == DEFAULT_CUTOFF_HZ
    t = task.time_grid()
    for d in range(4):
        ref = task.evaluate(t, d)
        err = np.abs(low.evaluate(t, d) + high.evaluate(t, d) - ref).max()
        assert err < TOL["sum"] * max(1.0, np.abs(ref).max())
    ends = np.array([0.0, task.duration])
    assert np.abs(low.position(ends) - task.position(ends)).max() < 1e-12
    assert np.abs(low.velocity(ends)).max() < 1e-12  # the task starts and ends at rest
    for d in range(4):
        assert np.abs(high.evaluate(ends, d)).max() < 1e-12
    # off the grid and off the pieces' joints, where the task's jerk has kinks
    interior = t[(t > 0.05 * task.duration) & (t < 0.95 * task.duration)] + 0.0123
    assert max(finite_difference_check(low, interior, h=1e-3)) < TOL["fd_rel"]
    assert max(finite_difference_check(high, interior, h=1e-3)) < TOL["fd_rel"]


def test_lowpass_gain_is_gaussian_with_minus_3db_at_cutoff():
    """A sampled sine through the split: interior gain exp(-2 pi^2 sigma^2 f^2), 1/sqrt(2) at
    f = cutoff."""
    fc = 0.05
    sigma = gaussian_sigma(fc)
    assert sigma == pytest.approx(math.sqrt(math.log(2)) / (2 * math.pi * fc))
    T = 200.0
    ts = np.linspace(0.0, T, 2001)
    interior = np.linspace(40.0, 160.0, 601)
    for f, expected in (
        (fc, 1 / math.sqrt(2)),
        (0.02, math.exp(-2 * (math.pi * sigma * 0.02) ** 2)),
    ):
        p = np.zeros((len(ts), 3))
        p[:, 1] = np.sin(2 * np.pi * f * ts)
        task = load_task({"samples": {"t": ts.tolist(), "p": p.tolist()}})
        low, _ = frequency_split(task, cutoff_hz=fc)
        y = low.position(interior)[:, 1]
        # zero phase: low = gain * sin(2 pi f t) exactly in the interior
        gain = float(
            np.dot(y, np.sin(2 * np.pi * f * interior))
            / np.dot(np.sin(2 * np.pi * f * interior), np.sin(2 * np.pi * f * interior))
        )
        assert gain == pytest.approx(expected, abs=TOL["gain"])
        assert np.abs(y - gain * np.sin(2 * np.pi * f * interior)).max() < TOL["gain"]


def test_lowpass_rejects_bad_cutoff():
    task = load_task("line")
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(InvalidRequestError) as e:
            frequency_split(task, cutoff_hz=bad)
        assert e.value.field == "cutoff_hz"
