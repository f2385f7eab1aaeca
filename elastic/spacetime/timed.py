"""A timed joint-space motion: the continuation the lookahead keeps and checks.

Rows ``(t_i, q_i)``, times in seconds from the scene's snapshot (``t_0 = 0``, strictly
increasing), configurations in radians; between rows the arm moves linearly in joint space and
in time,

    q(t) = q_i + (t - t_i) / (t_{i+1} - t_i) (q_{i+1} - q_i),   t_i <= t <= t_{i+1},

and it holds its last configuration after the last row. Joint values are real numbers, not
reduced modulo 2 pi: a row-to-row interpolation follows the motion that was planned.

Design note (acceleration limits, the dynamics issue): the state of a continuation then becomes
``(q, q̇, t)``. This type is the piecewise-linear case, whose velocity is piecewise constant
(:meth:`TimedMotion.velocities`, per segment). A later ``velocities (K, n)`` field (the joint
velocities at the rows, a cubic or ruckig profile between them) would extend it; every method
here would keep its meaning (``at`` then interpolating that profile).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.errors import InputError

_TIME_EPS = 1e-9  # s: rows closer than this to a cut are merged into it


def _frozen(a: NDArray) -> NDArray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _positive(value: float, name: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"{name} must be finite and > 0, got {value!r}")
    return v


@dataclass(frozen=True, eq=False)
class TimedMotion:
    """A piecewise-linear motion ``q(t)`` (module docstring).

    Attributes:
        times: ``(K,)`` s, ``times[0] == 0``, strictly increasing, K >= 1.
        configs: ``(K, n)`` rad, finite.

    Raises:
        InputError: shapes, non-finite values, a first time not 0 or times not increasing.
    """

    times: NDArray
    configs: NDArray

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float)
        q = np.asarray(self.configs, dtype=float)
        if t.ndim != 1 or t.size == 0 or q.ndim != 2 or q.shape[0] != t.size or q.shape[1] == 0:
            raise InputError(f"times (K,) and configs (K, n) needed, got {t.shape} and {q.shape}")
        if not (np.isfinite(t).all() and np.isfinite(q).all()):
            raise InputError("a timed motion's times and configs must be finite")
        if t[0] != 0.0 or np.any(np.diff(t) <= 0):
            raise InputError(f"times must start at 0 and increase strictly, got {t.tolist()}")
        object.__setattr__(self, "times", _frozen(t))
        object.__setattr__(self, "configs", _frozen(q))

    @classmethod
    def trusted(cls, times: NDArray, configs: NDArray) -> TimedMotion:
        """A motion from arrays known to be valid (float ``(K,)`` times from 0, strictly
        increasing, finite ``(K, n)`` configs), unchecked: for the lookahead's candidates, built
        every tick from motions and configurations that were validated once. The arrays are
        made read-only, not copied (the caller gives them up)."""
        motion = object.__new__(cls)
        for name, a in (("times", times), ("configs", configs)):
            a.setflags(write=False)
            object.__setattr__(motion, name, a)
        return motion

    @classmethod
    def hold(cls, q: ArrayLike, horizon: float, dt: float) -> TimedMotion:
        """Holding ``q (n,)`` still: rows every ``dt`` s (> 0) from 0 to ``N dt >= horizon``
        (s, >= 0), ``N = ceil(horizon / dt)``."""
        dt = _positive(dt, "dt")
        h = float(horizon)
        if not (math.isfinite(h) and h >= 0):
            raise InputError(f"horizon must be finite and >= 0, got {horizon!r}")
        steps = max(0, math.ceil(h / dt - 1e-9))
        row = np.asarray(q, dtype=float).reshape(1, -1)
        return cls(np.arange(steps + 1) * dt, np.repeat(row, steps + 1, axis=0))

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.configs.shape[1])

    @property
    def duration(self) -> float:
        """The last row's time (s)."""
        return float(self.times[-1])

    @property
    def start(self) -> NDArray:
        """``(n,)`` the configuration at t = 0."""
        return self.configs[0]

    @property
    def end(self) -> NDArray:
        """``(n,)`` the last configuration (held after the motion's end)."""
        return self.configs[-1]

    def at(self, t: ArrayLike) -> NDArray:
        """``(..., n)`` the configurations at times ``t (...)`` (s), by linear interpolation;
        times before 0 give the first row, after the end the last (the motion holds)."""
        if isinstance(t, (float, int, np.floating)):  # one time (every tick): no array calls
            return self._at_one(float(t))
        tt = np.asarray(t, dtype=float)
        if not np.isfinite(tt).all():
            raise InputError(f"sample times must be finite, got {t!r}")
        if len(self.times) == 1:
            return np.broadcast_to(self.configs[0], (*tt.shape, self.n)).copy()
        tt = np.clip(tt, 0.0, self.duration)
        i = np.clip(np.searchsorted(self.times, tt, side="right") - 1, 0, len(self.times) - 2)
        t0, t1 = self.times[i], self.times[i + 1]
        frac = ((tt - t0) / (t1 - t0))[..., None]
        return self.configs[i] + frac * (self.configs[i + 1] - self.configs[i])

    def _at_one(self, t: float) -> NDArray:
        """:meth:`at` of one time ``t`` (s), by the same arithmetic."""
        if not math.isfinite(t):
            raise InputError(f"sample times must be finite, got {t!r}")
        times = self.times
        last = len(times) - 2
        if last < 0:
            return self.configs[0].copy()
        t = min(max(t, 0.0), float(times[-1]))
        i = min(max(int(times.searchsorted(t, side="right")) - 1, 0), last)
        t0, t1 = times[i], times[i + 1]
        a = self.configs[i]
        return a + ((t - t0) / (t1 - t0)) * (self.configs[i + 1] - a)

    def velocities(self) -> NDArray:
        """``(K - 1, n)`` rad/s: each segment's constant joint velocity."""
        return np.diff(self.configs, axis=0) / np.diff(self.times)[:, None]

    def speeds(self) -> NDArray:
        """``(K - 1,)`` rad/s: each segment's max-norm joint speed ``|Δq|_inf / Δt``."""
        return np.abs(self.velocities()).max(axis=1, initial=0.0)

    def after(self, elapsed: float) -> TimedMotion:
        """The rest of the motion from ``elapsed`` s on, re-timed to start at 0 there (the
        configuration then first; the last one when ``elapsed`` is past the end)."""
        e = float(elapsed)
        if not (math.isfinite(e) and e >= 0):
            raise InputError(f"elapsed must be finite and >= 0, got {elapsed!r}")
        keep = self.times > e + _TIME_EPS
        times = np.concatenate(([0.0], self.times[keep] - e))
        configs = np.vstack((self.at(e)[None], self.configs[keep]))
        return TimedMotion.trusted(times, configs)  # times > e + eps kept: increasing

    def joined(self, start: ArrayLike, max_joint_speed: float) -> TimedMotion:
        """The straight move from ``start (n,)`` to this motion's first configuration at the
        speed limit (``|Δq|_inf / max_joint_speed`` s, rad/s > 0), then this motion, delayed by
        that time."""
        v = _positive(max_joint_speed, "max_joint_speed")
        q0 = np.asarray(start, dtype=float)
        if q0.shape != (self.n,) or not np.isfinite(q0).all():
            raise InputError(f"start must be a finite ({self.n},) configuration, got {start!r}")
        lead = float(np.max(np.abs(self.configs[0] - q0))) / v
        if lead <= _TIME_EPS:
            return self
        return TimedMotion.trusted(
            np.concatenate(([0.0], self.times + lead)), np.vstack((q0[None], self.configs))
        )

    def extended(self, horizon: float, dt: float | None = None) -> TimedMotion:
        """This motion, then holding its last configuration until at least ``horizon`` s: one
        more row at ``horizon``, or rows every ``dt`` s when given. Unchanged if long enough."""
        h = float(horizon)
        if not math.isfinite(h):
            raise InputError(f"horizon must be finite, got {horizon!r}")
        if h <= self.duration + _TIME_EPS:
            return self
        if dt is None:
            extra = np.array([h])
        else:
            step = _positive(dt, "dt")
            count = math.ceil((h - self.duration) / step - 1e-9)
            extra = self.duration + step * np.arange(1, count + 1)
        configs = np.vstack((self.configs, np.repeat(self.end[None], len(extra), axis=0)))
        return TimedMotion.trusted(np.concatenate((self.times, extra)), configs)

    def retime_from(
        self,
        elapsed: float,
        start: ArrayLike | None = None,
        max_joint_speed: float | None = None,
        horizon: float | None = None,
        dt: float | None = None,
    ) -> TimedMotion:
        """The previous continuation re-timed for a new state ``elapsed`` s after it began:
        :meth:`after` ``elapsed``; if the arm is at ``start`` instead of on the motion, joined
        from there (:meth:`joined`, needs ``max_joint_speed``); then held until ``horizon``
        (:meth:`extended`) when given."""
        out = self.after(elapsed)
        if start is not None:
            if max_joint_speed is None:
                raise InputError("retime_from with a start needs max_joint_speed")
            out = out.joined(start, max_joint_speed)
        if horizon is not None:
            out = out.extended(horizon, dt)
        return out

    def __repr__(self) -> str:
        return f"TimedMotion(K={len(self.times)}, n={self.n}, duration={self.duration:.4g} s)"
