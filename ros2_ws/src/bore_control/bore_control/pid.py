"""A discrete PID controller: output limits, anti-windup, filtered derivative, reference filter.

Pure Python (no numpy, no rclpy): one :meth:`PID.update` is a handful of float operations, cheap
enough for the 100 Hz hot path of every control node and for the 1 kHz module simulations.

Discrete form, for a sample time ``dt`` (deterministic: the same inputs and ``dt`` sequence give
the same outputs)::

    r_f[k] = r_f[k-1] + a (r[k] - r_f[k-1]),  a = 1 - exp(-dt / tau_r)  (exact ZOH first-order filter;
                                                                       a = 1 when tau_r = 0)
    e[k]   = r_f[k] - y[k]
    D[k]   = (tau_d D[k-1] + (y[k] - y[k-1])) / (tau_d + dt)            (backward-Euler filtered dy/dt)
    v[k]   = kp e[k] + I[k-1] - kd D[k]                                 (derivative on the measurement:
                                                                         no kick on reference steps)
    u[k]   = clip(v[k], lo, hi)

and the integral ``I`` advances by ``ki e[k] dt`` with one of the anti-windup schemes:

* ``"back_calculation"``: ``I += ki e dt + (dt / T_t) (u - v)`` with the tracking time ``T_t``
  (default: ``sqrt(T_i T_d)`` with ``T_i = kp/ki``, ``T_d = kd/kp`` when both exist, ``T_i`` without
  derivative action, ``dt`` without proportional action); the correction factor ``dt/T_t`` is
  capped at 1 so that a short ``T_t`` never overshoots the limit.
* ``"clamping"``: conditional integration. The integral does not move while the output is
  saturated and the error would push it further into saturation, and it never leaves the output
  limits itself.
* ``"none"``: plain integration (for tests and comparisons).
"""

from __future__ import annotations

import math

ANTIWINDUP_MODES = ("back_calculation", "clamping", "none")


def _check_gain(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name} = {value!r}: expected a number in [0, inf)")
    value = float(value)
    if not math.isfinite(value) or value < 0.0:
        raise ValueError(f"{name} = {value!r}: out of range, valid range [0, inf) (finite)")
    return value


class PID:
    """PID with output limits, anti-windup, a filtered derivative on the measurement and a reference filter.

    Args:
        kp, ki, kd: proportional, integral (per second) and derivative (seconds) gains, finite, >= 0.
        output_limits: ``(lo, hi)`` with ``lo <= hi``; either may be infinite.
        derivative_filter_tau: time constant (s) of the first-order filter on the measurement's
            derivative; 0 = raw backward difference.
        reference_filter_tau: time constant (s) of the first-order filter on the reference; 0 = none.
        antiwindup: ``"back_calculation"``, ``"clamping"`` or ``"none"``.
        tracking_time: back-calculation tracking time ``T_t`` (s, > 0); ``None`` = the default above.

    Raises:
        ValueError: naming the parameter, its value and the valid range.
    """

    __slots__ = (
        "_cache_a",
        "_cache_dt",
        "_cache_kt",
        "_deriv",
        "_hi",
        "_integral",
        "_lo",
        "_mode",
        "_output",
        "_prev_meas",
        "_ref_f",
        "_saturated",
        "_tau_d",
        "_tau_r",
        "_tracking_time",
        "kd",
        "ki",
        "kp",
    )

    def __init__(
        self,
        kp: float,
        ki: float,
        kd: float,
        *,
        output_limits: tuple[float, float] = (-math.inf, math.inf),
        derivative_filter_tau: float = 0.0,
        reference_filter_tau: float = 0.0,
        antiwindup: str = "back_calculation",
        tracking_time: float | None = None,
    ) -> None:
        self.kp = _check_gain("kp", kp)
        self.ki = _check_gain("ki", ki)
        self.kd = _check_gain("kd", kd)
        self._tau_d = _check_gain("derivative_filter_tau", derivative_filter_tau)
        self._tau_r = _check_gain("reference_filter_tau", reference_filter_tau)
        if antiwindup not in ANTIWINDUP_MODES:
            raise ValueError(
                f"antiwindup = {antiwindup!r}: unknown mode, valid are {', '.join(ANTIWINDUP_MODES)}"
            )
        self._mode = antiwindup
        if tracking_time is not None:
            tt = _check_gain("tracking_time", tracking_time)
            if tt <= 0.0:
                raise ValueError(f"tracking_time = {tracking_time!r}: out of range, valid range (0, inf)")
            self._tracking_time: float | None = tt
        else:
            self._tracking_time = None
        self._lo = -math.inf
        self._hi = math.inf
        self.set_output_limits(*output_limits)
        self._cache_dt = -1.0
        self._cache_a = 1.0
        self._cache_kt = 0.0
        self.reset()

    # ------------------------------------------------------------------ configuration

    @property
    def output_limits(self) -> tuple[float, float]:
        return (self._lo, self._hi)

    def set_output_limits(self, lo: float, hi: float) -> None:
        """Change the output limits (cheap: callable every tick). The integral is kept within them."""
        lo = float(lo)
        hi = float(hi)
        if math.isnan(lo) or math.isnan(hi) or not lo <= hi:
            raise ValueError(f"output_limits = ({lo!r}, {hi!r}): need lo <= hi (either may be infinite)")
        self._lo = lo
        self._hi = hi
        if self._mode == "clamping" and hasattr(self, "_integral"):
            self._integral = min(max(self._integral, lo), hi)

    def parameters_changed(self) -> None:
        """Gains or filter constants were changed in place (live parameters): recompute the
        coefficients at the next update."""
        self._cache_dt = -1.0

    def default_tracking_time(self, dt: float) -> float:
        """The back-calculation tracking time used for sample time ``dt``."""
        if self._tracking_time is not None:
            return self._tracking_time
        if self.kp > 0.0 and self.ki > 0.0:
            ti = self.kp / self.ki
            if self.kd > 0.0:
                return math.sqrt(ti * self.kd / self.kp)
            return ti
        return dt

    # ------------------------------------------------------------------ state

    @property
    def integral(self) -> float:
        """The integral term (in output units)."""
        return self._integral

    @property
    def filtered_reference(self) -> float | None:
        """The reference after the reference filter (None before the first update)."""
        return self._ref_f

    @property
    def output(self) -> float:
        """The last (limited) output."""
        return self._output

    @property
    def saturated(self) -> bool:
        """True if the last output was limited."""
        return self._saturated

    def reset(
        self, measurement: float | None = None, reference: float | None = None, output: float = 0.0
    ) -> None:
        """Reset the controller state.

        Args:
            measurement: the current measurement (seeds the derivative: no kick on the first update);
                None = the first update seeds it.
            reference: the reference filter's state; None = the filter starts at the first update's
                measurement (bumpless start from where the plant is), or its reference if unfiltered.
            output: the integral is set so that, with zero error, the output equals this value.
        """
        self._prev_meas = None if measurement is None else float(measurement)
        self._ref_f = None if reference is None else float(reference)
        self._deriv = 0.0
        self._integral = min(max(float(output), self._lo), self._hi)
        self._output = self._integral
        self._saturated = False

    # ------------------------------------------------------------------ update

    def _coefficients(self, dt: float) -> None:
        self._cache_dt = dt
        self._cache_a = 1.0 - math.exp(-dt / self._tau_r) if self._tau_r > 0.0 else 1.0
        self._cache_kt = min(dt / self.default_tracking_time(dt), 1.0)

    def update(self, reference: float, measurement: float, dt: float) -> float:
        """Advance one sample of ``dt`` seconds and return the limited output."""
        if not dt > 0.0 or dt == math.inf:
            raise ValueError(f"dt = {dt!r}: out of range, valid range (0, inf)")
        if not (math.isfinite(reference) and math.isfinite(measurement)):
            raise ValueError(f"non-finite input: reference = {reference!r}, measurement = {measurement!r}")
        if dt != self._cache_dt:
            self._coefficients(dt)

        ref_f = self._ref_f
        if ref_f is None:
            ref_f = measurement if self._tau_r > 0.0 else reference
        ref_f += self._cache_a * (reference - ref_f)
        self._ref_f = ref_f

        prev = self._prev_meas
        if prev is None or self.kd == 0.0:
            deriv = 0.0
        else:
            deriv = (self._tau_d * self._deriv + (measurement - prev)) / (self._tau_d + dt)
        self._deriv = deriv
        self._prev_meas = measurement

        error = ref_f - measurement
        integral = self._integral
        raw = self.kp * error + integral - self.kd * deriv
        lo = self._lo
        hi = self._hi
        out = min(max(raw, lo), hi)
        self._saturated = out != raw
        step = self.ki * error * dt

        mode = self._mode
        if mode == "back_calculation":
            if self.ki > 0.0:  # without integral action the integral stays at its reset bias
                integral += step + self._cache_kt * (out - raw)
        elif mode == "clamping":
            if not ((raw > hi and step > 0.0) or (raw < lo and step < 0.0)):
                integral += step
            integral = min(max(integral, lo), hi)
        else:
            integral += step
        self._integral = integral
        self._output = out
        return out
