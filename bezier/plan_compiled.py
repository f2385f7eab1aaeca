"""The compiled path of the 2-link Bezier planner: :mod:`bezier._kernels_plan`, a batch per call.

:func:`eligible` says when it applies (numba on, two links, no joint limits, no self-collision, a
finite scene); :func:`try_batch` is :meth:`bezier.candidates.PlanContext.try_candidates`'s
compiled twin (the context calls it), :func:`paper_stage` the paper's stage of
:meth:`bezier.planner.BezierPlanner.plan_detailed` in one call. The numpy code of
:mod:`bezier.candidates` is the reference; the tests compare the two.
"""

from __future__ import annotations

import weakref
from math import comb
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from elastic import jit
from elastic.geometry import clearance_compiled
from elastic.jit import kernel_array

if TYPE_CHECKING:
    from elastic.geometry.arm import PlanarArm
    from elastic.geometry.clearance import ClearanceKernel

_COEF: dict[int, NDArray] = {}
_STATIC: weakref.WeakKeyDictionary[Any, tuple] = weakref.WeakKeyDictionary()


def eligible(arm: PlanarArm, kernel: ClearanceKernel) -> bool:
    """True when the compiled kernels plan for ``arm`` in ``kernel``'s scene."""
    return jit.compiled() and applies(arm, kernel)


def applies(arm: PlanarArm, kernel: ClearanceKernel) -> bool:
    """True when the kernels handle ``arm`` and ``kernel``'s scene (whether or not numba is
    on): two links, no joint limits, no self-collision, every obstacle number finite."""
    return arm.n == 2 and not arm.has_limits and not arm.self_pairs.size and bool(kernel._finite)


def static_scene(kernel: ClearanceKernel) -> tuple:
    """``(arm, circ, cidx, poly, pidx, sat)``, the snapshot of ``kernel``'s scene as the kernels
    take it (built once per kernel; :func:`bezier._kernels_certify.clearances` for the layout,
    ``sat (9, Mp, V)`` the separating-axis arrays stacked): the obstacles at ``dt = 0`` of
    their path tables, so the distances are those of ``kernel.clearance``."""
    got = _STATIC.get(kernel)
    if got is None:
        lengths, base, radii, _, _, sat, _ = clearance_compiled._args(kernel)
        pk = kernel.packed
        arm = np.zeros((5, len(lengths)))
        arm[0], arm[1] = lengths, radii
        arm[2], arm[3] = 1.0 / (lengths * lengths), np.sqrt(1.0 / (lengths * lengths))
        arm[4, :2] = base
        circ = np.column_stack((pk.circle_center + pk.circle_shift(0.0), pk.circle_radius))
        shift = pk.polygon_shift(0.0).reshape(-1, 2)
        poly = np.column_stack((pk.polygon_center + shift, pk.polygon_radius, shift))
        got = (
            arm, np.ascontiguousarray(circ.reshape(-1, 3)),
            np.array(pk.circle_index, dtype=np.int64),
            np.ascontiguousarray(poly.reshape(-1, 5)),
            np.array(pk.polygon_index, dtype=np.int64),
            np.ascontiguousarray(np.stack(sat), dtype=float),
        )  # fmt: skip
        _STATIC[kernel] = got
    return got


def coefficients(degree: int) -> NDArray:
    """``(degree + 1,)`` the binomial coefficients ``C(n, i)`` (cached)."""
    coef = _COEF.get(degree)
    if coef is None:
        coef = _COEF[degree] = np.array([comb(degree, k) for k in range(degree + 1)], float)
    return coef


def geometry(
    arm: PlanarArm, r_in: float, r_out: float, resolution: float, margin: float, exact: float
) -> NDArray:
    """The kernels' ``geo (11,)`` array (:mod:`bezier._kernels_plan`'s docstring): lengths,
    base, the reachable annulus' radii, resolution (rad), margin and ``exact_below`` (length
    units), and the reach beyond each joint."""
    l1, l2 = arm.lengths.tolist()
    bx, by = arm.base.tolist()
    r0, r1 = arm.reach.tolist()
    return np.array([l1, l2, bx, by, r_in, r_out, resolution, margin, exact, r0, r1])


class Batch(NamedTuple):
    """What :func:`try_batch` returns: the winner (-1: none), its rows ``t (N,)`` and ``q (N,
    2)``, the reason code and refusal count of :func:`bezier._kernels_plan.try_batch`, and the
    batch's dense ``q (K, D, 2)``, ``reach (K,)`` and ``clear (K, D)``."""

    winner: int
    t: NDArray
    q: NDArray
    why: int
    refused: int
    q_dense: NDArray
    reach: NDArray
    clear: NDArray


def try_batch(
    kernel: ClearanceKernel,
    control: NDArray,
    basis: NDArray,
    t_dense: NDArray,
    workspace: bool,
    geo: NDArray,
    elbow: str,
    start: NDArray,
    goal: NDArray,
) -> Batch:
    """The first certified curve of ``control (K, P, 2)`` by the compiled kernel."""
    from bezier import _kernels_plan  # numba is imported only on this path

    k, d = control.shape[0], basis.shape[0]
    q_dense = np.empty((k, d, 2))
    reach = np.empty(k, dtype=bool)
    clear = np.empty((k, d))
    fn: Any = _kernels_plan.try_batch  # a numba dispatcher
    winner, t, q, why, refused = fn(
        np.ascontiguousarray(control, dtype=float), coefficients(control.shape[1] - 1),
        basis, t_dense, 1 if workspace else 0, geo, 1 if elbow != "down" else -1,
        kernel_array(start), kernel_array(goal), *static_scene(kernel), q_dense, reach, clear,
    )  # fmt: skip
    return Batch(int(winner), t, q, int(why), int(refused), q_dense, reach, clear)
