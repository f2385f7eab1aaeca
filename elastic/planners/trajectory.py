"""Joint-space trajectories: configurations with optional time stamps."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.validate import as_float_array, positive

MAX_RESAMPLE_ROWS = 1_000_000
"""The most rows :meth:`Trajectory.resample` creates (16 MB of float64 for two joints); a finer
step raises :class:`~elastic.errors.InputError` before anything is allocated."""


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A piecewise-linear joint-space path.

    Configurations are unwrapped (consecutive rows differ by the actual joint motion, never by a
    2 pi jump), so the path between rows is the straight segment ``q_j -> q_{j+1}``.

    Attributes:
        configs: ``(N, n)`` joint angles (rad), N >= 1.
        times: ``(N,)`` non-decreasing time stamps (s), or ``None`` when untimed.
    """

    configs: NDArray
    times: NDArray | None = None

    def __init__(self, configs: ArrayLike, times: ArrayLike | None = None) -> None:
        q = as_float_array(configs, "configs", (None, None))
        if q.shape[0] < 1 or q.shape[1] < 1:
            raise InputError(f"configs must have shape (N, n) with N, n >= 1, got {q.shape}")
        q = q.copy()
        q.setflags(write=False)
        object.__setattr__(self, "configs", q)
        t = None
        if times is not None:
            t = as_float_array(times, "times", (q.shape[0],)).copy()
            if np.any(np.diff(t) < 0):
                raise InputError("times must be non-decreasing")
            t.setflags(write=False)
        object.__setattr__(self, "times", t)

    @classmethod
    def _trusted(cls, q: NDArray, t: NDArray | None) -> Trajectory:
        """A trajectory of arrays already valid (finite float64, ``q (N >= 1, n >= 1)``, ``t``
        ``(N,)`` non-decreasing or None) that nothing else holds: no checks, no copies."""
        out = object.__new__(cls)
        q.setflags(write=False)
        if t is not None:
            t.setflags(write=False)
        object.__setattr__(out, "configs", q)
        object.__setattr__(out, "times", t)
        return out

    def __len__(self) -> int:
        return int(self.configs.shape[0])

    @property
    def start(self) -> NDArray:
        """``(n,)`` the first configuration."""
        return self.configs[0]

    @property
    def end(self) -> NDArray:
        """``(n,)`` the last configuration."""
        return self.configs[-1]

    @property
    def length(self) -> float:
        """Joint-space length ``sum_j |q_{j+1} - q_j|`` (rad, Euclidean norm per step)."""
        return float(np.sum(np.linalg.norm(np.diff(self.configs, axis=0), axis=1)))

    @property
    def max_step(self) -> float:
        """The largest single-joint change between consecutive rows (rad); 0 for one row."""
        if len(self) < 2:
            return 0.0
        return float(np.max(np.abs(np.diff(self.configs, axis=0))))

    def end_effector(self, arm: PlanarArm) -> NDArray:
        """``(N, 2)`` end-effector positions along the trajectory."""
        return arm.end_effector(self.configs)

    def resample(self, max_step: float) -> Trajectory:
        """Insert evenly spaced configurations so no joint moves more than ``max_step`` per row.

        Every original row is kept; segment ``j`` is split into ``ceil(max|dq_j| / max_step)``
        equal parts, and time stamps are interpolated linearly.

        Raises:
            InputError: ``max_step`` not finite and > 0, or the result would have more than
                :data:`MAX_RESAMPLE_ROWS` rows (checked before allocating).
        """
        step = positive(max_step, "max_step")
        q = self.configs
        if len(self) < 2:
            return self
        dq = np.diff(q, axis=0)
        with np.errstate(over="ignore", invalid="ignore"):  # inf parts are refused below
            parts_f = np.maximum(1.0, np.ceil(np.max(np.abs(dq), axis=1) / step - 1e-12))
        rows = float(parts_f.sum()) + 1
        if not rows <= MAX_RESAMPLE_ROWS:
            raise InputError(
                f"resampling at max_step={max_step!r} would make {rows:.3g} rows, more than "
                f"{MAX_RESAMPLE_ROWS}: use a coarser step"
            )
        parts = parts_f.astype(int)
        seg = np.repeat(np.arange(len(dq)), parts)
        first = np.cumsum(parts) - parts  # each segment's first new row
        frac = (np.arange(seg.size) - first[seg]) / parts[seg]  # k / p, k < p, per segment
        new_q = np.vstack((q[seg] + frac[:, None] * dq[seg], q[-1:]))
        new_t = None
        if self.times is not None:
            dt = np.diff(self.times)
            new_t = np.append(self.times[seg] + frac * dt[seg], self.times[-1])
        valid = np.isfinite(new_q).all() and (
            new_t is None or (np.isfinite(new_t).all() and not (np.diff(new_t) < 0).any())
        )  # else (overflow far out) the checked constructor raises
        return Trajectory._trusted(new_q, new_t) if valid else Trajectory(new_q, new_t)

    def with_times(self, times: ArrayLike) -> Trajectory:
        """The same configurations with new time stamps ``(N,)``."""
        return Trajectory(self.configs, times)

    def timed(self, max_joint_speed: float, t0: float = 0.0) -> Trajectory:
        """Time stamps moving each segment at ``max_joint_speed`` (rad/s) in its fastest joint."""
        speed = positive(max_joint_speed, "max_joint_speed")
        dt = np.max(np.abs(np.diff(self.configs, axis=0)), axis=1, initial=0.0) / speed
        return Trajectory(self.configs, t0 + np.concatenate(([0.0], np.cumsum(dt))))
