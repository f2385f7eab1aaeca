"""The campaign's dynamics axis (``python -m sim.bench --dynamics none,accel2,accel2-jerk20``).

A dynamics is a name for the arm's rate limits (:class:`~sim.episode.EpisodeConfig`'s
``max_joint_accel`` and ``max_joint_jerk``): ``none`` (no limit, the default), ``accelA``
(``|q''| <= A`` rad/s^2), ``jerkJ`` (``|q'''| <= J`` rad/s^3) or ``accelA-jerkJ``. Records carry
the canonical name (:func:`dynamics_name`: numbers as ``%g``), so cells and episode keys tell
the dynamics apart (:func:`sim.bench.campaign.schema.cell_key`).
"""

from __future__ import annotations

import math
import re

from elastic.errors import InputError
from sim.bench.campaign.schema import DEFAULT_DYNAMICS
from sim.episode import EpisodeConfig

__all__ = ["DEFAULT_DYNAMICS", "dynamics_name", "parse_dynamics"]

_NUMBER = r"[0-9]*\.?[0-9]+(?:e[+-]?[0-9]+)?"
_PATTERN = re.compile(rf"(?:accel(?P<a>{_NUMBER}))?-?(?:jerk(?P<j>{_NUMBER}))?")


def parse_dynamics(name: str) -> tuple[float | None, float | None]:
    """``(max_joint_accel, max_joint_jerk)`` of a dynamics name (module docstring).

    Raises:
        InputError: not such a name, or a limit not finite and > 0.
    """
    if name == DEFAULT_DYNAMICS:
        return None, None
    m = _PATTERN.fullmatch(name)
    if not name or m is None or not (m["a"] or m["j"]) or name[0] == "-" or name[-1] == "-":
        raise InputError(
            f"unknown dynamics {name!r}; valid: none, accelA, jerkJ or accelA-jerkJ "
            "(A in rad/s^2, J in rad/s^3)"
        )
    if m["a"] and m["j"] and "-jerk" not in name:
        raise InputError(f"unknown dynamics {name!r}; write accelA-jerkJ")
    out = tuple(None if x is None else float(x) for x in (m["a"], m["j"]))
    if any(v is not None and not (math.isfinite(v) and v > 0) for v in out):
        raise InputError(f"dynamics {name!r}: a limit must be finite and > 0")
    return out[0], out[1]


def dynamics_name(config: EpisodeConfig) -> str:
    """The canonical dynamics name of an episode's rate limits."""
    parts = []
    if config.max_joint_accel is not None:
        parts.append(f"accel{config.max_joint_accel:g}")
    if config.max_joint_jerk is not None:
        parts.append(f"jerk{config.max_joint_jerk:g}")
    return "-".join(parts) or DEFAULT_DYNAMICS
