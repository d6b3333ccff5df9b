"""PID: validation, limits, anti-windup, derivative on the measurement, reference filter, settling."""

from __future__ import annotations

import math

import pytest
from bore_control.pid import PID

pytestmark = pytest.mark.unit


def simulate_first_order(
    pid: PID, reference: float, gain: float, tau: float, dt: float, steps: int, y0: float = 0.0
) -> list[float]:
    """Closed loop with the plant dy/dt = (gain*u - y)/tau (exact ZOH), returns the measurements."""
    y = y0
    a = math.exp(-dt / tau)
    out = []
    for _ in range(steps):
        u = pid.update(reference, y, dt)
        y = a * y + (1.0 - a) * gain * u
        out.append(y)
    return out


def simulate_integrator(
    pid: PID, reference: float, gain: float, dt: float, steps: int, y0: float = 0.0
) -> tuple[list[float], list[float]]:
    """Closed loop with the plant dy/dt = gain*u (a velocity-commanded joint), returns y and u."""
    y = y0
    ys, us = [], []
    for _ in range(steps):
        u = pid.update(reference, y, dt)
        y += gain * u * dt
        ys.append(y)
        us.append(u)
    return ys, us


@pytest.mark.parametrize("name", ["kp", "ki", "kd"])
@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf])
def test_rejects_bad_gains_naming_parameter_value_and_range(name: str, bad: float) -> None:
    gains = {"kp": 1.0, "ki": 1.0, "kd": 1.0}
    gains[name] = bad
    with pytest.raises(ValueError) as err:
        PID(**gains)
    text = str(err.value)
    assert name in text and repr(float(bad)) in text and "[0, inf)" in text


def test_rejects_bad_options() -> None:
    with pytest.raises(ValueError, match="antiwindup"):
        PID(1, 0, 0, antiwindup="magic")
    with pytest.raises(ValueError, match="output_limits"):
        PID(1, 0, 0, output_limits=(1.0, -1.0))
    with pytest.raises(ValueError, match="tracking_time"):
        PID(1, 1, 0, tracking_time=0.0)
    with pytest.raises(ValueError, match="derivative_filter_tau"):
        PID(1, 1, 0, derivative_filter_tau=-0.1)
    with pytest.raises(TypeError, match="kp"):
        PID("1", 0, 0)  # type: ignore[arg-type]
    pid = PID(1, 0, 0)
    with pytest.raises(ValueError, match="dt"):
        pid.update(1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="non-finite"):
        pid.update(math.nan, 0.0, 0.01)


def test_output_limits() -> None:
    pid = PID(10.0, 0.0, 0.0, output_limits=(-2.0, 3.0))
    assert pid.update(100.0, 0.0, 0.01) == 3.0 and pid.saturated
    assert pid.update(-100.0, 0.0, 0.01) == -2.0
    assert pid.update(0.1, 0.0, 0.01) == pytest.approx(1.0) and not pid.saturated


class DocumentedPID:
    """The discrete law of bore_control.pid's docstring with back-calculation, written out again
    (no caching, no state sharing): the independent expectation of :func:`test_follows_the_documented_law`."""

    def __init__(self, kp: float, ki: float, kd: float, lo: float, hi: float, tau_d: float, tau_r: float):
        self.kp, self.ki, self.kd, self.lo, self.hi, self.tau_d, self.tau_r = kp, ki, kd, lo, hi, tau_d, tau_r
        self.r_f: float | None = None
        self.y_prev: float | None = None
        self.d = 0.0
        self.i = 0.0

    def update(self, r: float, y: float, dt: float) -> float:
        a = 1.0 - math.exp(-dt / self.tau_r)
        r_f = y if self.r_f is None else self.r_f  # the filter starts at the first measurement
        self.r_f = r_f = r_f + a * (r - r_f)
        self.d = 0.0 if self.y_prev is None else (self.tau_d * self.d + (y - self.y_prev)) / (self.tau_d + dt)
        self.y_prev = y
        e = r_f - y
        v = self.kp * e + self.i - self.kd * self.d
        u = min(max(v, self.lo), self.hi)
        t_t = math.sqrt((self.kp / self.ki) * self.kd / self.kp)  # sqrt(T_i T_d)
        self.i += self.ki * e * dt + min(dt / t_t, 1.0) * (u - v)
        return u


def test_follows_the_documented_law() -> None:
    """Closed loop on a first-order plant (saturating at first, so the anti-windup acts), with a dt
    that changes: the outputs are those of the documented discrete law, to round-off, and depend on
    nothing but the inputs and the dt sequence (two controllers updated alternately do not interact)."""
    gains = dict(output_limits=(-5, 5), derivative_filter_tau=0.02, reference_filter_tau=0.05)
    pid, other = PID(2.0, 3.0, 0.1, **gains), PID(2.0, 3.0, 0.1, **gains)
    ref = DocumentedPID(2.0, 3.0, 0.1, -5.0, 5.0, 0.02, 0.05)
    y, saturated = 0.0, 0
    for k in range(500):
        dt = 0.01 if k % 7 else 0.013
        u = pid.update(4.5, y, dt)
        assert u == pytest.approx(ref.update(4.5, y, dt), rel=1e-12, abs=1e-12), k
        assert other.update(4.5, y, dt) == u  # same inputs and dt: bit-identical
        saturated += pid.saturated
        a = math.exp(-dt / 0.5)
        y = a * y + (1.0 - a) * u
    assert 0 < saturated < 500  # both branches of the limit were exercised
    assert abs(y - 4.5) < 1e-3


@pytest.mark.parametrize("mode", ["back_calculation", "clamping"])
def test_step_response_settles_on_first_order_plant(mode: str) -> None:
    pid = PID(2.0, 4.0, 0.05, output_limits=(-10, 10), derivative_filter_tau=0.02, antiwindup=mode)
    ys = simulate_first_order(pid, 1.0, gain=1.0, tau=0.5, dt=0.01, steps=1000)
    assert abs(ys[-1] - 1.0) < 1e-3
    assert max(ys) < 1.25  # well damped


def test_no_derivative_kick_on_reference_step() -> None:
    pid = PID(1.0, 0.0, 10.0, derivative_filter_tau=0.0)
    pid.reset(measurement=0.0, reference=0.0)
    assert pid.update(0.0, 0.0, 0.01) == 0.0
    # A unit reference step: only the proportional part responds (kd * dr/dt would be 1000).
    assert pid.update(1.0, 0.0, 0.01) == pytest.approx(1.0)


def test_derivative_acts_on_measurement_through_filter() -> None:
    raw = PID(0.0, 0.0, 1.0)
    filt = PID(0.0, 0.0, 1.0, derivative_filter_tau=0.09)
    for pid in (raw, filt):
        pid.reset(measurement=0.0)
    # measurement ramps at 1/s: raw derivative -1 at once, filtered one approaches it.
    assert raw.update(0.0, 0.01, 0.01) == pytest.approx(-1.0)
    first = filt.update(0.0, 0.01, 0.01)
    assert first == pytest.approx(-0.1)
    out = first
    for k in range(2, 200):
        out = filt.update(0.0, 0.01 * k, 0.01)
    assert out == pytest.approx(-1.0, rel=1e-6)


def test_first_update_without_reset_measurement_has_no_kick() -> None:
    pid = PID(0.0, 0.0, 5.0)
    assert pid.update(0.0, 123.0, 0.01) == 0.0


def test_reference_filter_time_constant() -> None:
    tau, dt = 0.2, 0.001
    pid = PID(1.0, 0.0, 0.0, reference_filter_tau=tau)
    pid.reset(measurement=0.0, reference=0.0)
    for _ in range(round(tau / dt)):
        pid.update(1.0, 0.0, dt)
    assert pid.filtered_reference == pytest.approx(1.0 - math.exp(-1.0), rel=1e-9)


def test_reference_filter_starts_from_measurement_when_unseeded() -> None:
    pid = PID(1.0, 0.0, 0.0, reference_filter_tau=0.2)
    out = pid.update(10.0, 4.0, 0.01)
    assert pid.filtered_reference == pytest.approx(4.0 + 6.0 * (1 - math.exp(-0.05)))
    assert out == pytest.approx(pid.filtered_reference - 4.0)


@pytest.mark.parametrize("mode", ["back_calculation", "clamping"])
def test_no_windup_at_saturation(mode: str) -> None:
    """Long saturation, then a reference reversal: the anti-windup PID leaves saturation at once."""
    dt = 0.01
    limits = (-1.0, 1.0)
    pid = PID(1.0, 2.0, 0.0, output_limits=limits, antiwindup=mode)
    naive = PID(1.0, 2.0, 0.0, output_limits=limits, antiwindup="none")
    # Plant blocked (measurement stuck at 0) for 5 s with a reference of 10: deep saturation.
    for _ in range(500):
        pid.update(10.0, 0.0, dt)
        naive.update(10.0, 0.0, dt)
    assert pid.integral <= limits[1] + 1e-9
    assert naive.integral > 50.0
    # The reference drops below the measurement: the output must reverse within 1 s (the integral
    # sits at most at the limit), where the wound-up one stays saturated for about 50 s.
    outs = [pid.update(-0.5, 0.0, dt) for _ in range(100)]
    naive_outs = [naive.update(-0.5, 0.0, dt) for _ in range(100)]
    assert outs[-1] < 0.0
    assert all(o == limits[1] for o in naive_outs)


def test_overshoot_small_after_saturated_step() -> None:
    """A large step on a velocity-commanded joint: saturated travel, then little overshoot."""
    pid = PID(5.0, 1.0, 0.0, output_limits=(-1.0, 1.0), antiwindup="clamping")
    ys, _ = simulate_integrator(pid, 10.0, gain=1.0, dt=0.01, steps=3000)
    assert max(ys) < 10.0 * 1.02
    assert abs(ys[-1] - 10.0) < 1e-3


def test_reset_sets_bumpless_output() -> None:
    pid = PID(1.0, 1.0, 0.0, output_limits=(-5.0, 5.0))
    pid.reset(measurement=2.0, reference=2.0, output=3.0)
    assert pid.update(2.0, 2.0, 0.01) == pytest.approx(3.0)
    pid.reset(output=100.0)
    assert pid.integral == 5.0


def test_set_output_limits_keeps_integral_within() -> None:
    pid = PID(0.0, 1.0, 0.0, output_limits=(-10, 10), antiwindup="clamping")
    for _ in range(100):
        pid.update(5.0, 0.0, 0.01)
    pid.set_output_limits(-1.0, 1.0)
    assert pid.integral == 1.0
    assert pid.output_limits == (-1.0, 1.0)
