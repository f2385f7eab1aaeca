"""The fabrics planner for a planar arm among moving discs: runs in the worker, in the fabrics venv.

Imported only by :func:`~sim.bench.strategies.fabrics_worker.main` (it needs ``fabrics``,
``forwardkinematics``, ``mpscenes`` and ``casadi``, which the project's environment does not
have). Built from the worker's setup (:func:`~sim.bench.strategies.fabrics_wire.setup_message`):

- Kinematics: :class:`PointsFk`, a small subclass of ``forwardkinematics``' planar arm (whose
  own links are of unit length) with the setup's link lengths; its "links" are named points on
  the links, ``p<link>_<index>`` at arc length ``s`` along link ``link``:
  ``p = sum_{k < link} L_k (cos a_k, sin a_k) + s (cos a_link, sin a_link)``, ``a_k = q_0 + ... +
  q_k`` (joint ``k``'s angle is relative to link ``k - 1``, the project's convention).
- Obstacles: fabrics' dynamic spheres in 2-D (``number_dynamic_obstacles = M``, fixed when it is
  built) against every point, each point a sphere of the setup's body radius; fabrics has no
  capsule leaf for moving obstacles. Obstacle accelerations are zero (constant-velocity motion,
  the prediction every strategy of the campaign gets).
- Goal: a ``staticJointSpaceSubGoal`` on all joints, with the setup's goal weight.
- Mode ``acc``: :meth:`FabricsPlanner.action` returns ``compute_action``'s joint acceleration.

Every runtime input of the concretised function is passed on every tick (fabrics treats an
omitted input as zero without a word): the build fails if one is not.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import casadi as ca
import fabrics_wire as wire  # the worker put its own directory on the path
import numpy as np
from fabrics.planner.parameterized_planner import ParameterizedFabricPlanner
from forwardkinematics.planarFks.planarArmFk import PlanarArmFk
from mpscenes.goals.goal_composition import GoalComposition


class PointsFk(PlanarArmFk):
    """``forwardkinematics``' planar arm with real link lengths; links are named points.

    Args:
        lengths: ``(n,)`` link lengths (length units).
        points: name -> ``(link, s)``: the point at arc length ``s`` along link ``link``.
    """

    def __init__(self, lengths: list[float], points: dict[str, tuple[int, float]]) -> None:
        super().__init__(len(lengths))
        self._lengths = [float(v) for v in lengths]
        self._points = dict(points)

    def _xy(self, q: Any, name: Any, cos: Any, sin: Any) -> tuple[Any, Any]:
        if name not in self._points:
            raise KeyError(f"no collision point {name!r}; points: {sorted(self._points)}")
        link, s = self._points[name]
        x = y = a = 0.0
        for k in range(link):
            a = a + q[k]
            x, y = x + self._lengths[k] * cos(a), y + self._lengths[k] * sin(a)
        a = a + q[link]
        return x + s * cos(a), y + s * sin(a)

    def casadi(
        self,
        q: Any,
        child_link: Any,
        parent_link: Any = None,
        link_transformation: Any = None,
        position_only: bool = False,
    ) -> Any:
        """The point's position ``(2,)``, a casadi expression in ``q``."""
        if not position_only or parent_link not in (None, 0) or link_transformation is not None:
            raise NotImplementedError("PointsFk: positions in the base frame only")
        return ca.vertcat(*self._xy(q, child_link, ca.cos, ca.sin))

    def numpy(
        self,
        q: Any,
        child_link: Any,
        parent_link: Any = None,
        link_transformation: Any = None,
        position_only: bool = False,
    ) -> Any:
        """The point's position ``(2,)``."""
        if not position_only or parent_link not in (None, 0) or link_transformation is not None:
            raise NotImplementedError("PointsFk.numpy: positions in the base frame only")
        return np.array(self._xy(np.asarray(q, dtype=float), child_link, np.cos, np.sin))


def _goal(n: int, weight: float) -> GoalComposition:
    sub_goal = {
        "weight": weight,
        "is_primary_goal": True,
        "indices": list(range(n)),
        "desired_position": [0.0] * n,  # the goal is a runtime input, x_goal_0
        "epsilon": 0.01,
        "type": "staticJointSpaceSubGoal",
    }
    return GoalComposition(name="goal", content_dict={"subgoal0": sub_goal})


def _versions() -> dict[str, str]:
    from importlib.metadata import version

    out = {"python": sys.version.split()[0]}
    for dist in ("fabrics", "casadi", "numpy", "forwardkinematics", "mpscenes"):
        out[dist] = version(dist)
    return out


class FabricsPlanner:
    """A concretised ``ParameterizedFabricPlanner`` for the setup (see the module docstring)."""

    def __init__(self, setup: dict[str, Any]) -> None:
        t0 = time.perf_counter()
        lengths = setup["lengths"]
        self.n, self.m = len(lengths), int(setup["n_obstacles"])
        names = {f"p{k}_{j}": (int(k), float(s)) for j, (k, s) in enumerate(setup["points"])}
        self.n_points = len(names)
        self._fk = PointsFk(lengths, names)
        planner = ParameterizedFabricPlanner(self.n, self._fk, **setup["planner"])
        planner.set_components(
            collision_links=list(names),
            goal=_goal(self.n, float(setup["goal_weight"])),
            number_obstacles=0,
            number_dynamic_obstacles=self.m,
            dynamic_obstacle_dimension=2,
        )
        planner.concretize(mode="acc")
        self._planner = planner
        q = ca.SX.sym("q", self.n)
        points = [self._fk.casadi(q, name, position_only=True) for name in names]
        self._points = ca.Function("points", [q], [ca.horzcat(*points).T])
        self._kw: dict[str, Any] = {f"radius_body_{name}": setup["body_radius"] for name in names}
        self._kw["weight_goal_0"] = float(setup["goal_weight"])
        self._kw.update(
            self._tick_inputs(wire.Tick(*(np.zeros(self.n),) * 3, np.zeros((self.m, 5))))
        )
        missing = sorted(set(planner._funs.function().name_in()) - set(self._kw))
        if missing:
            raise RuntimeError(f"runtime inputs the worker would not pass: {missing}")
        self.info = {
            "build_seconds": time.perf_counter() - t0,
            "points": self.n_points,
            "inputs": len(self._kw),
            "versions": _versions(),
        }

    def _tick_inputs(self, tick: wire.Tick) -> dict[str, Any]:
        kw: dict[str, Any] = {"q": tick.q, "qdot": tick.qdot, "x_goal_0": tick.goal}
        zero = np.zeros(2)
        for i, (x, y, vx, vy, r) in enumerate(tick.obstacles):
            kw[f"x_obst_dynamic_{i}"] = np.array((x, y))
            kw[f"xdot_obst_dynamic_{i}"] = np.array((vx, vy))
            kw[f"xddot_obst_dynamic_{i}"] = zero
            kw[f"radius_obst_dynamic_{i}"] = float(r)
        return kw

    def action(self, tick: wire.Tick) -> wire.Action:
        """``compute_action``'s joint acceleration, timed; when it comes back exactly zero, the
        magnitude it discarded (the concretised function evaluated again on the same inputs)."""
        self._kw.update(self._tick_inputs(tick))
        t0 = time.perf_counter()
        qddot = np.asarray(self._planner.compute_action(**self._kw), dtype=float).reshape(self.n)
        seconds = time.perf_counter() - t0
        magnitude = float(np.linalg.norm(qddot))
        if not np.any(qddot):
            raw = self._planner._funs.evaluate(**self._kw)["action"]
            magnitude = float(np.linalg.norm(raw))
        return wire.Action(qddot, magnitude, seconds)

    def points(self, q: np.ndarray) -> np.ndarray:
        """``(n_points, 2)`` the collision points at ``q``, from the expressions fabrics uses."""
        return np.array(self._points(q)).reshape(self.n_points, 2)
