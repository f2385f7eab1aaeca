"""Time stamps and the bubble (elastic tunnel) tests that connect, split and prune a strip.

Connection (Quinlan & Khatib 1993, extended to moving obstacles): nodes ``q_j, q_{j+1}`` with
time stamps ``t_j, t_{j+1}`` and clearances ``rho_j, rho_{j+1}`` (each against the obstacles
predicted at its own time) are connected through free space when

    D_j + v_max |t_{j+1} - t_j| < rho_j + rho_{j+1},   D_j = sum_k R_k |q_{j+1,k} - q_{j,k}|,

the test of :func:`elastic.planners.certify.certify_path` without bisection: the bubbles shrink by
how far
the fastest obstacle can travel between the two time stamps. A nan clearance fails every test here
(they are written ``bound < rho``), so it counts as collision.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.arm import PlanarArm
from elastic.planners.certify import bubble_bound


def node_times(configs: NDArray, max_joint_speed: float) -> NDArray:
    """``(N,)`` s: ``t_j = sum_{i<j} max_k |q_{i+1,k} - q_{i,k}| / max_joint_speed``, t_0 = 0."""
    t = np.zeros(len(configs))
    step = configs[1:] - configs[:-1]
    np.abs(step, out=step)
    np.add.accumulate(np.maximum.reduce(step, axis=1), out=t[1:])
    t /= max_joint_speed
    return t


def segment_bounds(arm: PlanarArm, a: NDArray, b: NDArray, dt: NDArray, v_max: float) -> NDArray:
    """``(...)``: ``D + v_max |dt|``, how far any arm point and any obstacle may close in.

    ``D`` is :func:`elastic.planners.certify.bubble_bound` of the segment ``a -> b``.
    """
    return bubble_bound(arm, b - a) + v_max * np.abs(dt)


def connected(
    arm: PlanarArm, configs: NDArray, times: NDArray, rho: NDArray, v_max: float
) -> NDArray:
    """``(N-1,)`` bool: segment j passes ``D_j + v_max |dt_j| < rho_j + rho_{j+1}``."""
    bound = segment_bounds(arm, configs[:-1], configs[1:], np.diff(times), v_max)
    with np.errstate(invalid="ignore"):  # inf + -inf (beside a node outside the limits) fails
        return bound < rho[:-1] + rho[1:]


def removable(
    arm: PlanarArm,
    configs: NDArray,
    times: NDArray,
    rho: NDArray,
    v_max: float,
    overlap: float,
) -> NDArray:
    """``(N,)`` bool: interior nodes that can be dropped, no two of them adjacent.

    Node j is redundant when its neighbours connect with margin (eband's ``checkOverlap``):
    ``D(q_{j-1}, q_{j+1}) + v_max |t_{j+1} - t_{j-1}| < overlap (rho_{j-1} + rho_{j+1})``. In a run
    of consecutive redundant nodes every other one is kept, so each new segment was tested.
    Dropping a node shortens the later time stamps (triangle inequality), so the tested time gap is
    an upper bound of the new one.
    """
    out = np.zeros(len(configs), dtype=bool)
    if len(configs) < 3:
        return out
    bound = segment_bounds(arm, configs[:-2], configs[2:], times[2:] - times[:-2], v_max)
    with np.errstate(invalid="ignore"):  # inf + -inf: not removable
        cand = bound < overlap * (rho[:-2] + rho[2:])
    # Position within each run of True: index minus the index of the run's first element.
    idx = np.arange(cand.size)
    start = cand & ~np.concatenate(([False], cand[:-1]))
    run_start = np.maximum.accumulate(np.where(start, idx, 0))
    out[1:-1] = cand & ((idx - run_start) % 2 == 0)
    return out
