"""The arm: :class:`PlanarArm` (its kinematics in :mod:`elastic.geometry.kinematics`) and the
named arms :data:`PRESETS` the demo and the campaign use.
"""

from __future__ import annotations

import math

from elastic.geometry.kinematics import ELBOWS, Elbow, PlanarArm

__all__ = ["ELBOWS", "PRESETS", "Elbow", "PlanarArm"]

_ELBOW_LIMIT = 2.6  # rad (149 deg): a typical revolute joint's range, short of folding flat


PRESETS: dict[str, PlanarArm] = {
    "paper": PlanarArm((10.0, 7.0)),
    "3link": PlanarArm(
        (8.0, 6.0, 3.0),
        link_radius=(0.2, 0.15, 0.1),
        joint_limits=((-math.pi, math.pi),) + ((-_ELBOW_LIMIT, _ELBOW_LIMIT),) * 2,
        self_collision=True,
    ),
    "5link": PlanarArm(
        (5.0, 4.0, 3.5, 2.5, 2.0),
        link_radius=(0.2, 0.17, 0.14, 0.12, 0.1),
        joint_limits=((-math.pi, math.pi),) + ((-_ELBOW_LIMIT, _ELBOW_LIMIT),) * 4,
        self_collision=True,
    ),
    "7link": PlanarArm(
        (3.5, 3.0, 2.7, 2.4, 2.1, 1.8, 1.5),
        link_radius=(0.2, 0.18, 0.16, 0.15, 0.13, 0.12, 0.1),
        joint_limits=((-math.pi, math.pi),) + ((-_ELBOW_LIMIT, _ELBOW_LIMIT),) * 6,
        self_collision=True,
    ),
}
"""The named arms. ``"paper"`` is the paper's 2-link arm (segments, no limits). ``"3link"``,
``"5link"`` and ``"7link"`` have the paper's reach (17 length units, so the paper's scenes and the
campaign's layouts fit them), links tapering from 0.2 to 0.1 in radius, the base joint limited to
``[-pi, pi]`` (a base that does not turn past its cable), the other joints to +-2.6 rad (149
degrees), and self-collision on: with these ranges link 2 can fold back onto link 0. ``"7link"``
is redundant by 5 for the end effector's 2-D position, the null space the task-consistent strip
moves in (:mod:`elastic.strip.task_consistent`)."""
