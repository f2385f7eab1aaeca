"""The strip's node update: one deformation sweep of its interior nodes.

Brock & Khatib, "Elastic Strips: A Framework for Motion Generation in Human Environments", IJRR
2002, on the elastic band's update (Quinlan & Khatib, ICRA 1993): every interior node
``j = 1 .. N-2`` moves along the sum of the forces on it (:mod:`elastic.strip.forces`),

    Gamma_j = Gamma_ext,j + k_c (q_{j-1} + q_{j+1} - 2 q_j) - k_p (q_j - q_j^ref),

with its component along ``q_{j+1} - q_{j-1}`` removed (eband_local_planner's
``suppressTangentialForces``) and, with ``task_consistent``, projected into the end effector's
null space (:mod:`elastic.strip.task_consistent`). All nodes move at once (a Jacobi sweep):

    q_j <- clip_box(q_j + Gamma_j min(min(alpha_j max_step, r_j) / |Gamma_j|_inf, alpha_j)),

``r_j = neighbour_step min(|q_j - q_{j-1}|_inf, |q_{j+1} - q_j|_inf)`` (rad): the max-norm step
is at most ``alpha_j max_step`` and never jumps past a neighbour; ``clip_box`` projects onto the
joint limits (an arm without limits: none). The anti-oscillation factor ``alpha_j`` (eband's
device) halves, down to ``min_step_factor``, when ``Gamma_j . Gamma_j^prev < 0`` or the move is
rejected, and grows by ``step_growth`` up to 1 otherwise. A move is accepted where the node's
clearance stays above ``safety_margin`` or does not decrease. The compiled kernel
(:mod:`elastic.strip.strip_kernels`) computes the same steps; this numpy path is its reference.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from elastic import jit
from elastic.geometry.scene import Scene
from elastic.strip.evaluate import NodeEvaluator
from elastic.strip.forces import contraction, suppress_tangential
from elastic.strip.nodes import StripNodes
from elastic.strip.task_consistent import task_consistent_force

RELAXED = 1e-9
"""rad: a sweep whose largest step is below this is skipped (the strip is relaxed)."""


def interior_force(ev: NodeEvaluator, nodes: StripNodes, external: NDArray | None) -> NDArray:
    """``(N-2, n)``: ``Gamma_j`` of the module docstring on the interior nodes.

    ``external (N, n)``: the repulsion on every node, or None (none in reach).
    """
    p = ev.params
    q = nodes.q
    total = contraction(q, p.contraction_gain)
    if external is not None:
        total += external[1:-1]
    if p.posture_gain:
        total -= p.posture_gain * (q[1:-1] - nodes.ref[1:-1])
    total = suppress_tangential(total, q)
    if p.task_consistent:  # the end-effector path kept (elastic.strip.task_consistent)
        return task_consistent_force(ev.arm, q[1:-1], total, nodes.ref[1:-1])
    return total


def steps(
    ev: NodeEvaluator, nodes: StripNodes, external: NDArray | None
) -> tuple[NDArray, NDArray] | None:
    """``(step (N-2, n) rad, alpha (N-2,))`` of the interior nodes, or None when all negligible.

    The step and the new factors of the module docstring (before the joint-limit projection and
    the acceptance test); ``nodes.prev[1:-1]`` becomes ``Gamma``. Scaling the clamped step (not
    the raw force) makes the halving damp even when the force is far above the clamp. Compiled
    (:func:`steps_compiled`) when :mod:`elastic.jit` is on and not ``task_consistent``.
    """
    p = ev.params
    q = nodes.q
    if jit.compiled() and not p.task_consistent:  # the option has no compiled form
        return steps_compiled(ev, nodes, external)
    gamma = interior_force(ev, nodes, external)
    alpha = nodes.alpha[1:-1]
    reversed_ = np.add.reduce(gamma * nodes.prev[1:-1], axis=1) < 0
    alpha = np.where(
        reversed_,
        np.maximum(0.5 * alpha, p.min_step_factor),
        np.minimum(1.0, alpha * p.step_growth),
    )
    nodes.prev[1:-1] = gamma
    biggest = np.maximum.reduce(np.abs(gamma), axis=1)
    gaps = np.maximum.reduce(np.abs(q[1:] - q[:-1]), axis=1)  # (N-1,) max-norm spacing
    room = p.neighbour_step * np.minimum(gaps[:-1], gaps[1:])
    scale = np.minimum(alpha * p.max_step, room) / np.maximum(biggest, 1e-300)
    np.minimum(scale, alpha, out=scale)
    if not np.maximum.reduce(biggest * scale) > RELAXED:
        return None
    return gamma * scale[:, None], alpha


def steps_compiled(
    ev: NodeEvaluator, nodes: StripNodes, external: NDArray | None
) -> tuple[NDArray, NDArray] | None:
    """:func:`steps` by the compiled kernel (:mod:`elastic.strip.strip_kernels`)."""
    from elastic.strip import strip_kernels as _kernels_strip

    p, q = ev.params, nodes.q
    step, alpha = np.empty((len(q) - 2, q.shape[1])), np.empty(len(q) - 2)
    ext = q if external is None else external  # not read without external forces
    factors = (p.min_step_factor, p.step_growth, p.max_step, p.neighbour_step)
    kernel: Any = _kernels_strip.steps  # a numba dispatcher
    moves = kernel(
        q, ext, external is not None, nodes.ref, float(p.posture_gain),
        float(p.contraction_gain), nodes.alpha, nodes.prev, factors, RELAXED, step, alpha,
    )  # fmt: skip
    return (step, alpha) if moves else None


def sweep(ev: NodeEvaluator, nodes: StripNodes, scene: Scene, forces: bool) -> bool | None:
    """One deformation sweep of the interior nodes (module docstring), in place.

    Needs ``nodes.ext`` (measured here when stale and ``scene`` has anything that makes forces);
    ``forces``: measure the repulsion at the moved nodes too (for a later sweep). A move is kept
    where the node's clearance stays above ``safety_margin`` or does not decrease; elsewhere the
    node stays and its ``alpha`` halves. Returns None when no node would move (nothing
    evaluated), else True when the state is exactly evaluated (every move accepted: clearances
    at the current times), False when the nodes were retimed after a partial move.
    """
    p = ev.params
    q = nodes.q
    if len(q) < 3:
        return None
    if nodes.ext is None and not ev.empty(scene):
        nodes.ext = ev.measure(scene, q, nodes.tau, True)[1]
    moved = steps(ev, nodes, nodes.ext)
    if moved is None:
        return None
    step, alpha = moved
    cand = q.copy()
    cand[1:-1] += step
    if ev.arm.has_limits:  # the step projected onto the joint limits' box
        cand[1:-1] = np.clip(cand[1:-1], ev.arm.lower, ev.arm.upper)
    t_c, tau_c = ev.times(cand)
    clear_c, ext_c = ev.measure(scene, cand, tau_c, forces)
    accept = (clear_c > p.safety_margin) | (clear_c >= nodes.clear)
    accept[0] = accept[-1] = True  # fixed end nodes: only the goal's time changed
    if accept.all():
        nodes.q, nodes.t, nodes.tau, nodes.ext, nodes.clear = cand, t_c, tau_c, ext_c, clear_c
        nodes.alpha[1:-1] = alpha
        return True
    halved = np.maximum(0.5 * alpha, p.min_step_factor)
    nodes.alpha[1:-1] = np.where(accept[1:-1], alpha, halved)
    nodes.q = np.where(accept[:, None], cand, q)
    nodes.clear = np.where(accept, clear_c, nodes.clear)
    if ext_c is not None and nodes.ext is not None:
        nodes.ext = np.where(accept[:, None], ext_c, nodes.ext)
    else:
        nodes.ext = None
    nodes.retime(ev)
    return False
