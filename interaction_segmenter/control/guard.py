"""The setpoint guard: the last step before any stiffness reaches a robot.

Whatever the controller proposes (a segment's stiffness rotated into the compliance frame, the
safe stiffness, a value read from a damaged file, NaN from a bug), `SetpointGuard.apply` returns
a stiffness that is finite, inside the clamps [k_min, k_max] and no further from the previous
output than ``max_rate * dt``, with dt measured on a steady clock (the caller passes
time.monotonic(): a wall clock or /clock that jumps cannot open the ramp). A non-finite or
malformed proposal is a *fault*: the guard ramps towards the safe stiffness instead and says why
(the node reports it as ERROR). Out-of-clamp proposals are clamped and counted.

`Limits` holds the clamps, ramp rates and the safe stiffness; it refuses values that are not
finite, not ordered (0 <= k_min <= safe <= k_max) or a rate that is not > 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Limits:
    k_min: tuple[float, float]  # translational N/m, rotational Nm/rad
    k_max: tuple[float, float]
    max_rate: tuple[float, float]  # per second
    safe: tuple[float, float]  # stiffness while inputs are stale, and on any fault

    def __post_init__(self) -> None:
        for name in ("k_min", "k_max", "max_rate", "safe"):
            values = getattr(self, name)
            if len(values) != 2 or not all(math.isfinite(float(v)) for v in values):
                raise ValueError(f"{name} must be two finite numbers, got {values!r}")
        for i in range(2):
            if not 0.0 <= self.k_min[i] <= self.k_max[i]:
                raise ValueError("need 0 <= k_min <= k_max")
            if not self.max_rate[i] > 0.0:
                raise ValueError("max_rate must be > 0")
            if not self.k_min[i] <= self.safe[i] <= self.k_max[i]:
                raise ValueError("the safe stiffness must lie within [k_min, k_max]")

    def per_axis(self, pair: tuple[float, float]) -> FloatArray:
        return np.array([pair[0]] * 3 + [pair[1]] * 3, dtype=np.float64)

    @property
    def safe_stiffness(self) -> FloatArray:
        return self.per_axis(self.safe)


def steady_step(now: float, last: float | None) -> tuple[float, float | None, bool]:
    """(dt, new last time, clock went back) on a steady clock: dt 0 on the first call, on a
    non-finite `now`, and when the clock went back (a steady clock does not; if it did, hold
    still rather than ramp)."""
    if not math.isfinite(now):
        return 0.0, last, False
    if last is None:
        return 0.0, now, False
    if now < last:
        return 0.0, last, True
    return now - last, now, False


@dataclass
class GuardOutput:
    stiffness: FloatArray  # (6,) what may be sent
    fault: str | None  # why the proposal was replaced by the safe stiffness (None: it was not)
    clamped: bool  # the proposal lay outside the clamps


@dataclass
class SetpointGuard:
    limits: Limits
    current: FloatArray = field(init=False)
    last_time: float | None = field(init=False, default=None)
    counts: dict[str, int] = field(init=False)

    def __post_init__(self) -> None:
        self._low = self.limits.per_axis(self.limits.k_min)
        self._high = self.limits.per_axis(self.limits.k_max)
        self._rate = self.limits.per_axis(self.limits.max_rate)
        self._safe = self.limits.safe_stiffness
        self.current = self._safe.copy()
        self.counts = {"guard_faults": 0, "guard_clamped": 0, "guard_clock_back": 0}

    def apply(self, proposed: FloatArray, now: float) -> GuardOutput:
        """The next output for `proposed` at steady time `now` (seconds)."""
        fault = None
        try:
            target = np.asarray(proposed, dtype=np.float64)
        except (TypeError, ValueError):
            target = np.full(1, np.nan)
        if target.shape != (6,):
            fault, target = f"setpoint of shape {target.shape}, not (6,)", self._safe
        elif not np.isfinite(target).all():
            fault, target = "non-finite setpoint", self._safe
        clamped = bool(((target < self._low) | (target > self._high)).any())
        if fault is not None:
            self.counts["guard_faults"] += 1
        elif clamped:
            self.counts["guard_clamped"] += 1
        dt, self.last_time, went_back = steady_step(now, self.last_time)
        if went_back:
            self.counts["guard_clock_back"] += 1
        wanted = np.clip(target, self._low, self._high)
        step = np.clip(wanted - self.current, -self._rate * dt, self._rate * dt)
        out = np.clip(self.current + step, self._low, self._high)
        if not np.isfinite(out).all():  # cannot happen with finite limits; never send it
            fault, out = "internal: non-finite output", self._safe.copy()
        self.current = out
        return GuardOutput(out.copy(), fault, clamped)

    def jump_to_safe(self, now: float) -> FloatArray:
        """The safe stiffness at once (deactivation, shutdown, a lost robot link): the one step
        that is not rate-limited; the safe values are the integrator's choice for that."""
        self.current = self._safe.copy()
        self.last_time = now
        return self.current.copy()
