"""The paper's stage of the 2-link planner by one compiled call (:mod:`bezier._kernels_paper`).

:func:`paper_plan` returns the plan the paper's stage of
:meth:`bezier.planner.BezierPlanner.plan_detailed` finds, or None when the compiled path does not
apply (:func:`bezier.plan_compiled.eligible`) or leaves the query to the reference (an end point
in collision, start = goal, another elbow branch, coinciding end effectors, no certified paper
curve): the planner then runs its numpy flow, which decides and reports as before.
"""

from __future__ import annotations

import weakref
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from bezier import plan_compiled
from bezier.candidates import DENSE, BezierPlan
from bezier.curve import bernstein
from elastic import jit
from elastic.planners.trajectory import Trajectory

if TYPE_CHECKING:
    from elastic.geometry.arm import PlanarArm
    from elastic.geometry.scene import Scene

_ANCHORS: weakref.WeakKeyDictionary[Any, NDArray] = weakref.WeakKeyDictionary()
_T_DENSE = np.linspace(0.0, 1.0, DENSE)
_BASES = np.zeros((5, DENSE, 6))  # degrees 1..5: the paper keeps at most four obstacles
for _deg in range(1, 6):
    _BASES[_deg - 1, :, : _deg + 1] = bernstein(_deg, _T_DENSE)
_GAINS: dict[tuple[float, ...], NDArray] = {}


def anchors(scene: Scene) -> NDArray:
    """``(M, 3)`` each obstacle's centre and radius (:func:`bezier.reduction.anchor`), cached."""
    got = _ANCHORS.get(scene)
    if got is None:
        rows = [(*np.asarray(o.center, dtype=float).tolist(), float(o.radius))
                for o in scene.obstacles]  # fmt: skip
        got = _ANCHORS[scene] = np.array(rows, dtype=float).reshape(-1, 3)
    return got


class _Prepared(NamedTuple):
    """What a plan reads of one (arm, scene) kernel, built once: whether the compiled path
    applies (besides numba being on), the packed scene, the anchors, the ``geo`` array without
    resolution and margin, and the widest link's radius."""

    ok: bool
    packed: tuple
    anchors: NDArray
    geo: NDArray
    radius: float


_PREPARED: weakref.WeakKeyDictionary[Any, _Prepared] = weakref.WeakKeyDictionary()


def _prepare(kernel: Any, scene: Scene) -> _Prepared:
    got = _PREPARED.get(kernel)
    if got is None:
        arm = kernel.arm
        ok = plan_compiled.applies(arm, kernel)
        lengths = arm.lengths
        r_out = float(lengths.sum())
        r_in = max(0.0, 2.0 * float(lengths.max()) - r_out)
        packed = plan_compiled.static_scene(kernel) if ok else ()
        geo = plan_compiled.geometry(arm, r_in, r_out, 0.0, 0.0, 0.0)
        radius = float(np.max(arm.link_radii))
        got = _PREPARED[kernel] = _Prepared(ok, packed, anchors(scene), geo, radius)
    return got


def paper_plan(
    arm: PlanarArm,
    resolution: float,
    margin: float,
    q0: NDArray,
    q1: NDArray,
    scene: Scene,
    gains: tuple[float, ...],
) -> BezierPlan | None:
    """The paper stage's plan from ``q0`` to ``q1`` (validated ``(2,)``, rad) for ``arm`` at
    ``resolution`` (rad) keeping ``margin`` (length units), trying the offset ``gains``, or
    None."""
    if arm.n != 2 or not jit.compiled():
        return None
    kernel = scene.kernel(arm)
    prep = _prepare(kernel, scene)
    if not prep.ok:
        return None
    from bezier import _kernels_paper  # numba is imported only on this path

    geo = prep.geo.copy()
    geo[6], geo[7], geo[8] = resolution, margin, margin + 1.0
    g = _GAINS.get(gains)
    if g is None:
        g = _GAINS[gains] = np.array(gains, dtype=float)
    fn: Any = _kernels_paper.paper_stage  # a numba dispatcher
    status, _, t, q, kept, k, control = fn(
        q0.copy(),
        q1.copy(),
        prep.anchors,
        g,
        prep.radius + margin,
        geo,
        _T_DENSE,
        _BASES,
        *prep.packed,
    )  # fmt: skip (copies: writable, so one specialisation whatever the caller passes)
    if status:
        return None
    idx = tuple(kept.tolist())
    return BezierPlan(Trajectory(q), "workspace", control, t, idx, np.full(len(idx), k), "paper")


def warm_up() -> None:
    """Load (or compile, about 20 s on an empty cache) the planner's kernels now: each is typed
    for its one signature, so importing their modules compiles them all (a no-op on the numpy
    path)."""
    if jit.compiled():
        from bezier import _kernels_paper  # noqa: F401  (imports the other two)


jit.register_warm_up(warm_up)
