"""The arms an episode can run: presets or custom lengths, their radii, limits and end points.

An episode names its arm by ``EpisodeConfig.arm``: a preset of :data:`elastic.geometry.arm.PRESETS`
("paper", "3link", "5link", "7link") or link lengths ``"8,6,4"``. ``link_radius`` and
``joint_limits`` override the arm's own (None keeps them: a preset's radii and limits;
:data:`DEFAULT_RADIUS` and no limits for "paper", as the demo always had, and for custom lengths,
whose non-adjacent links are checked against each other). The shuttle's two ends
(:func:`shuttle_ends`) are the paper's PARK and GOAL for "paper", the configurations in
:data:`PRESET_ENDS` for the other presets (collision-free against the arm itself and within its
limits; the layouts keep obstacles off them), and for custom lengths PARK and GOAL padded with
zeros, which must then be inside the given limits and free of self-collision.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from bezier.paper import GOAL, PARK
from elastic.errors import InputError
from elastic.geometry.arm import PRESETS, PlanarArm
from elastic.geometry.self_collision import self_clearance

DEFAULT_RADIUS = 0.1
"""Link half-width (units) of the paper's arm and of custom lengths when none is given."""

PRESET_ENDS: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "paper": (tuple(PARK.tolist()), tuple(GOAL.tolist())),
    "3link": ((math.pi / 2, math.pi / 4, math.pi / 4), (3 * math.pi / 4, math.pi / 2, math.pi / 4)),
    "5link": (
        (math.pi / 2, math.pi / 8, math.pi / 8, math.pi / 8, math.pi / 8),
        (3 * math.pi / 4, math.pi / 4, math.pi / 4, math.pi / 8, 0.0),
    ),
    "7link": (
        (math.pi / 2,) + (math.pi / 12,) * 6,
        (3 * math.pi / 4,) + (math.pi / 6,) * 3 + (math.pi / 12,) * 2 + (0.0,),
    ),
}
"""``name -> (park, goal)``: the shuttle's ends per preset (rad). The 3-, 5- and 7-link ends
point the arm up and bend it to the left as the paper's PARK and GOAL do (the end effector at
about (-6, 14) and (-13, 3)), well inside the joint limits and far from self-collision."""


def parse_lengths(text: str) -> tuple[float, ...]:
    """``"8,6,4"`` -> ``(8.0, 6.0, 4.0)``; raises InputError naming ``arm``."""
    try:
        lengths = tuple(float(x) for x in text.split(","))
    except ValueError:
        lengths = ()
    if not lengths or not all(math.isfinite(x) and x > 0 for x in lengths):
        names = ", ".join(PRESETS)
        raise InputError(f"arm must be a preset ({names}) or lengths L1,L2,... > 0, got {text!r}")
    return lengths


def parse_radius(text: str) -> float | tuple[float, ...]:
    """``"0.2"`` or ``"0.2,0.1,0.1"`` -> a float or one per link; raises InputError."""
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise InputError(f"link_radius must be R or R1,R2,... (>= 0), got {text!r}") from None
    return values[0] if len(values) == 1 else values


def parse_limits(text: str) -> tuple[tuple[float, float] | None, ...]:
    """``"-3.14:3.14,:,-2:2"`` -> one ``(lo, hi)`` per joint, ``:`` (or ``none``) unlimited."""
    out: list[tuple[float, float] | None] = []
    for part in text.split(","):
        part = part.strip()
        if part in (":", "none", ""):
            out.append(None)
            continue
        try:
            lo, hi = (float(x) for x in part.split(":"))
        except ValueError:
            raise InputError(
                f"joint_limits must be lo:hi per joint, comma-separated (':' for none): {text!r}"
            ) from None
        out.append((lo, hi))
    return tuple(out)


def make_arm(
    arm: str,
    link_radius: float | Sequence[float] | None = None,
    joint_limits: Sequence[tuple[float, float] | None] | None = None,
    max_joint_accel: float | None = None,
    max_joint_jerk: float | None = None,
) -> PlanarArm:
    """The :class:`PlanarArm` named ``arm`` with the overrides (module docstring).

    Raises:
        InputError: an unknown preset or bad lengths (the message starts ``arm``), a bad radius
            (``link_radius``) or bad limits (``joint_limits``), e.g. not one per joint.
    """
    if not isinstance(arm, str):
        raise InputError(f"arm must be a preset name or lengths 'L1,L2,...', got {arm!r}")
    preset = PRESETS.get(arm)
    lengths = preset.lengths.tolist() if preset is not None else parse_lengths(arm)
    radius: float | Sequence[float] = DEFAULT_RADIUS if link_radius is None else link_radius
    if link_radius is None and preset is not None and arm != "paper":
        radius = preset.link_radii.tolist()
    limits = joint_limits
    if limits is None and preset is not None:
        limits = preset.joint_limits
    collide = preset.self_collision if preset is not None else True
    try:
        return PlanarArm(
            lengths, radius, limits, self_collision=collide,
            max_joint_accel=max_joint_accel, max_joint_jerk=max_joint_jerk,
        )  # fmt: skip
    except InputError as exc:
        message = re.sub(r"^joint_limits\[(\d+)\]", r"joint_limits of joint \1", str(exc))
        if not message.startswith(("link_radius", "joint_limits", "max_joint_")):
            message = f"arm {message}"
        raise InputError(message) from None


def shuttle_ends(name: str, arm: PlanarArm) -> tuple[NDArray, NDArray]:
    """``(park, goal)`` of the shuttle for the arm named ``name`` (module docstring).

    Raises:
        InputError: an end outside the joint limits or in collision with the arm itself.
    """
    if name in PRESET_ENDS:
        park, goal = (np.array(e, dtype=float) for e in PRESET_ENDS[name])
    else:
        pad = np.zeros(max(arm.n - 2, 0))
        park = np.concatenate((PARK, pad))[: arm.n]
        goal = np.concatenate((GOAL, pad))[: arm.n]
    for label, q in (("PARK", park), ("GOAL", goal)):
        if not arm.within_limits(q):
            raise InputError(
                f"joint_limits exclude the shuttle's {label} {np.round(q, 4).tolist()} (rad)"
            )
        if not float(self_clearance(arm, q)) > 0:
            raise InputError(f"arm collides with itself at the shuttle's {label}")
    return park, goal
