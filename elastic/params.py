"""The tunables of the elastic strip and of the replanning loop, each validated on construction.

Lengths are in the scene's units, angles in rad, times in s. Both classes are frozen: a changed
value is a new object (:meth:`StripParams.replace`, :meth:`ReplannerParams.replace`, which name the
valid fields when given an unknown one). Why each default is what it is: ``docs/TUNING.md``.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import warnings
from dataclasses import InitVar, dataclass, field
from typing import Any, TypeVar

import numpy as np

from elastic.errors import InputError, UnknownOptionError

_P = TypeVar("_P", "StripParams", "ReplannerParams")

FALLBACK_MODES: tuple[str, ...] = ("sync", "process", "thread")
"""Values of ``ReplannerParams.fallback_mode``: plan inside the tick ("sync"), or beside the loop
in a forked process ("process") or a thread ("thread")."""
ASYNC_FALLBACK_MODES: tuple[str, ...] = ("process", "thread")
"""The values of ``ReplannerParams.fallback_mode`` that plan beside the loop."""


def _set(obj: object, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


def _real(
    obj: object, name: str, low: float, *, strict: bool, high: float = math.inf, inf: bool = False
) -> None:
    """Check field ``name`` is a real number in ``(low, high]`` (``[low, high]`` unless
    ``strict``), finite unless ``inf``; store it as a float. NaN is rejected."""
    _set(obj, name, real(getattr(obj, name), name, low, strict=strict, high=high, inf=inf))


def real(
    value: object, name: str, low: float, *, strict: bool, high: float = math.inf, inf: bool = False
) -> float:
    """``value`` as a float, checked to be a real number in ``(low, high]`` (``[low, high]``
    unless ``strict``), finite unless ``inf``; :class:`InputError` naming ``name`` otherwise.
    NaN is rejected."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name} must be a number, got {value!r}")
    v = float(value)
    above = v > low if strict else v >= low
    if not (above and v <= high) or (math.isinf(v) and not inf):  # nan fails both comparisons
        lo = f"({low:g}" if strict else f"[{low:g}"
        hi = "inf)" if math.isinf(high) else f"{high:g}]"
        finite = "" if inf else "finite and "
        raise InputError(f"{name} must be {finite}in {lo}, {hi}, got {value!r}")
    return v


def _integer(obj: object, name: str, low: int, high: int | None = None) -> None:
    """Check field ``name`` is an integer in ``[low, high]``; store it as an int."""
    value = getattr(obj, name)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"{name} must be an integer >= {low}, got {value!r}")
    v = int(value)
    if v < low or (high is not None and v > high):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise InputError(f"{name} must be an integer {bound}, got {value!r}")
    _set(obj, name, v)


def _replace(
    params: _P, overrides: dict[str, Any], what: str, deprecated: str, default: dict[str, Any]
) -> _P:
    """``params`` with ``overrides``: fields, or the ``deprecated`` keyword (its value from
    ``default`` when not overridden, else ``dataclasses.replace`` reads it back)."""
    valid = [f.name for f in dataclasses.fields(params)]
    for key in overrides:
        if key not in valid and key != deprecated:
            if isinstance(params, ReplannerParams) and key in _STRIP_FIELDS:
                what = f"{what} (a StripParams field: pass strip=StripParams({key}=...))"
            raise UnknownOptionError(what, key, valid)
    if not overrides:
        return params
    return dataclasses.replace(params, **{**default, **overrides})


@dataclass(frozen=True)
class StripParams:
    """Tunables of the elastic strip (:class:`~elastic.strip.elastic_strip.ElasticStrip`).

    Raises :class:`~elastic.errors.InputError` on construction for a value out of its range.

    Attributes:
        influence_distance: ``d0`` (length, > 0): obstacles farther than this exert no force.
        repulsion_gain: ``k_r`` (rad per length^2 per sweep, >= 0) of the repulsion
            ``Gamma = k_r J^T (d0 - d) n`` (:func:`elastic.strip.forces.repulsion_magnitude`).
        contraction_gain: ``k_c`` (dimensionless, >= 0) of ``k_c (q_{j-1} + q_{j+1} - 2 q_j)``.
            All nodes move at once (a Jacobi sweep), which damps a zig-zag by ``1 - 4 k_c`` per
            sweep: 0.25 removes it in one sweep, values above 0.5 amplify it.
        posture_gain: ``k_p`` (dimensionless, >= 0) of ``-k_p (q_j - q_j^ref)``, the pull toward
            the initial plan.
        max_step: rad (> 0), largest joint change of one node per sweep (max-norm clamp of the
            force, before the anti-oscillation factor scales it).
        neighbour_step: (dimensionless, > 0) a node's step per sweep is at most this times its
            max-norm distance to the nearer neighbour, so nodes never jump past their neighbours.
        step_growth: (>= 1) a node's anti-oscillation factor is multiplied by this per sweep
            without force reversal (up to 1); it halves on a reversal or a rejected move.
        min_step_factor: in (0, 1], the smallest anti-oscillation factor.
        sweeps: deformation sweeps per update (integer >= 0).
        safety_margin: length (>= 0): a move that ends closer than this to an obstacle is accepted
            only if it does not reduce the node's clearance.
        bubble_overlap: in (0, 1]: node j is removed when its neighbours pass the bubble test with
            ``overlap * (rho_{j-1} + rho_{j+1})`` (eband's ``min_bubble_overlap``).
        max_nodes: cap on the number of nodes (integer >= 2); insertion beyond it breaks the strip.
        predict: check each node against the obstacles predicted at its time stamp (and grow the
            bubble test by the obstacles' travel); ``False`` uses the current snapshot only.
        prediction_horizon: ``H`` (s, >= 0; ``inf`` allowed): node j is checked against the
            obstacles predicted at ``tau_j = min(t_j, H)``, not at its arrival time ``t_j``; the
            bubble test grows by ``v_max |tau_{j+1} - tau_j|``, and beyond ``H`` the scene is
            frozen at its prediction for ``H``.
        blocked_timeout: s (>= 0; 0 disables): a strip blocked ahead for longer than this (the sum
            of the ``dt`` given to ``update``) is reported as not converging.
        max_insert_depth: bisection levels per gap and update (integer >= 1).
        min_split: rad (>= 0): a failing segment whose largest joint change is below this is not
            split; its bubbles are then below about ``min_split * sum(lengths) / 2``, the strip
            touches an obstacle there.
        stall_updates: consecutive updates (integer >= 0; 0 disables) in which the strip's minimum
            clearance is below ``safety_margin`` and decreasing before the strip is reported as
            not converging.
        task_consistent: Brock & Khatib's task-consistent strip
        (:mod:`elastic.strip.task_consistent`): the
            forces act in the null space of the end effector's Jacobian and each node is pulled
            back onto its reference's end effector, so the end-effector path is kept while the
            posture deforms. Off by default.

    The joint speed limit that time-stamps the nodes is not a strip tunable but the robot's:
    ``ElasticStrip(arm, trajectory, max_joint_speed=...)``, and a replanner's strips take
    :attr:`ReplannerParams.max_joint_speed`. ``StripParams(max_joint_speed=...)`` is deprecated
    (a ``DeprecationWarning``; for one release a strip built on such params without its own
    ``max_joint_speed`` still uses it, a :class:`ReplannerParams` ignores it as before).
    """

    influence_distance: float = 3.0
    repulsion_gain: float = 0.005
    contraction_gain: float = 0.25
    posture_gain: float = 0.0
    max_step: float = 0.05
    neighbour_step: float = 0.5
    step_growth: float = 1.25
    min_step_factor: float = 1.0 / 64
    sweeps: int = 2
    safety_margin: float = 0.5
    bubble_overlap: float = 0.7
    max_nodes: int = 200
    predict: bool = True
    prediction_horizon: float = 1.0
    blocked_timeout: float = 2.0
    max_insert_depth: int = 6
    min_split: float = 3e-3
    stall_updates: int = 50
    task_consistent: bool = False
    max_joint_speed: InitVar[float | None] = None  # deprecated: ElasticStrip's argument

    def __post_init__(self, max_joint_speed: float | None) -> None:
        for name in ("influence_distance", "max_step", "neighbour_step"):
            _real(self, name, 0.0, strict=True)
        for name in ("repulsion_gain", "contraction_gain", "posture_gain", "safety_margin"):
            _real(self, name, 0.0, strict=False)
        for name in ("blocked_timeout", "min_split"):
            _real(self, name, 0.0, strict=False)
        _real(self, "prediction_horizon", 0.0, strict=False, inf=True)
        _real(self, "step_growth", 1.0, strict=False)
        _real(self, "min_step_factor", 0.0, strict=True, high=1.0)
        _real(self, "bubble_overlap", 0.0, strict=True, high=1.0)
        for name, low in (("sweeps", 0), ("max_nodes", 2), ("max_insert_depth", 1)):
            _integer(self, name, low)
        _integer(self, "stall_updates", 0)
        if not isinstance(self.predict, (bool, np.bool_)):
            raise InputError(f"predict must be a bool, got {self.predict!r}")
        _set(self, "predict", bool(self.predict))
        if not isinstance(self.task_consistent, (bool, np.bool_)):
            raise InputError(f"task_consistent must be a bool, got {self.task_consistent!r}")
        _set(self, "task_consistent", bool(self.task_consistent))
        _set(self, "_max_joint_speed", None)
        if max_joint_speed is not None:
            warnings.warn(
                "StripParams(max_joint_speed=...) is deprecated: pass "
                "ElasticStrip(arm, trajectory, max_joint_speed=...) (a Replanner's strips take "
                "ReplannerParams.max_joint_speed)",
                DeprecationWarning,
                stacklevel=3,
            )
            speed = real(max_joint_speed, "max_joint_speed", 0.0, strict=True)
            _set(self, "_max_joint_speed", speed)

    def replace(self, **overrides: Any) -> StripParams:
        """A copy with ``overrides`` (field names) replaced, validated.

        Raises:
            UnknownOptionError: a name that is not a field (the message lists the fields).
            InputError: a value out of its range.
        """
        return _replace(self, overrides, "strip parameter", "max_joint_speed", {})


def legacy_joint_speed(params: StripParams) -> float | None:
    """The deprecated ``StripParams(max_joint_speed=...)`` of ``params`` (rad/s), None when not
    given; also the read access ``params.max_joint_speed``."""
    value: float | None = params.__dict__["_max_joint_speed"]
    return value


# The InitVar's default is bound into __init__; its class attribute becomes the read access
# (and ``dataclasses.replace`` carries the deprecated value over through it).
setattr(StripParams, "max_joint_speed", property(legacy_joint_speed))  # noqa: B010


@dataclass(frozen=True)
class ReplannerParams:
    """Tunables of the replanning loop (:class:`~elastic.control.replanner.Replanner`), with its
    strip's.

    Raises :class:`~elastic.errors.InputError` on construction for a value out of its range.

    The joint speed limit is one value, ``max_joint_speed`` here: the replanner's strips are built
    with it (``ElasticStrip(..., max_joint_speed=params.max_joint_speed)``), so the strips' time
    stamps and the commanded motions use the same limit. :class:`StripParams` has no such field.

    Attributes:
        max_joint_speed: rad/s (> 0), the speed limit of every joint: ``|q - q_now|_inf <= v dt``.
        goal_tolerance: rad (> 0): the arm is at the goal when ``max_k |q_k - goal_k|`` is below
            this (the goal as given, not ``goal + 2 pi k``).
        slow_distance: length (> 0): below this strip clearance the arm slows down along the
            strip, ``s = v dt clip(c / slow_distance, min_speed_fraction, 1)``.
        min_speed_fraction: in (0, 1], the slowest speed along the strip, a fraction of the limit.
        evade_distance: length (>= 0): predicted clearance below which evasion is considered.
        evade_horizon: s (>= 0): how far ahead candidate motions are scored (velocity kept).
        max_score_samples: time samples per candidate over ``evade_horizon`` (integer >= 1).
        max_combined_joints: up to this many joints (integer in [0, 6]) the evasion tries every
            non-zero vector of ``{-1, 0, 1}^n`` (``3^n - 1`` directions), else only ``+-e_k``.
        escape_horizon: s (>= 0): how far ahead the evasion candidates are ranked (move, then stop).
        escape_samples: time samples between ``evade_horizon`` and ``escape_horizon`` (integer
            >= 0).
        escape_stops: s (each finite, >= 0): times at which a ranked escape may stop, besides
            never.
        keep_tolerance: length (>= 0): while evading, the last evasion velocity is kept unless
            another candidate's escape value is more than this better.
        resume_factor: (>= 1) while evading, the evasion threshold is this times
            ``evade_distance`` (hysteresis), and it scales the clearance cap of the escape scores.
        retry_interval: s (>= 0) between fallback attempts after a failure.
        margin: length (>= 0), extra clearance every commanded motion must keep.
        max_halvings: times a rejected step is halved before the next candidate (integer >= 0).
        motion_depth: bisection levels of :func:`~elastic.planners.certify.certify_motion` per
        motion
            (integer in [0, 16]; at most ``2^depth`` pieces).
        fallback_mode: one of :data:`FALLBACK_MODES`, where a plan (the first, or the
            fallback's) is made. "sync": inside the tick that needs it, which waits for it
            (deterministic). "process" (a forked process per replanner) or "thread": beside the
            loop (:mod:`elastic.control.planning`, :mod:`elastic.control.plan_worker`), and the
            tick never waits for it; the arm holds or evades with certified motions meanwhile,
            and the plan is used only once re-certified from the configuration it is then at
            (close the replanner: :meth:`~elastic.control.replanner.Replanner.close`).
            Deprecated, for one release, with a ``DeprecationWarning``: "async" (the process)
            and the keyword ``fallback_worker="process" | "thread"`` (which worker an
            asynchronous mode uses; with "sync" it changes nothing, as before).
        strip: the strip's tunables (:class:`StripParams`).
    """

    max_joint_speed: float = 1.0
    goal_tolerance: float = 1e-3
    slow_distance: float = 1.0
    min_speed_fraction: float = 0.25
    evade_distance: float = 0.75
    evade_horizon: float = 0.3
    max_score_samples: int = 8
    max_combined_joints: int = 3
    escape_horizon: float = 1.2
    escape_samples: int = 6
    escape_stops: tuple[float, ...] = (0.3, 0.6)
    keep_tolerance: float = 0.1
    resume_factor: float = 1.5
    retry_interval: float = 0.5
    margin: float = 0.0
    max_halvings: int = 4
    motion_depth: int = 8
    fallback_mode: str = "sync"
    strip: StripParams = field(default_factory=StripParams)
    fallback_worker: InitVar[str | None] = None  # deprecated: a value of fallback_mode

    def __post_init__(self, fallback_worker: str | None) -> None:
        for name in ("max_joint_speed", "goal_tolerance", "slow_distance"):
            _real(self, name, 0.0, strict=True)
        _real(self, "min_speed_fraction", 0.0, strict=True, high=1.0)
        for name in ("evade_distance", "evade_horizon", "escape_horizon", "keep_tolerance"):
            _real(self, name, 0.0, strict=False)
        for name in ("retry_interval", "margin"):
            _real(self, name, 0.0, strict=False)
        _real(self, "resume_factor", 1.0, strict=False)
        _integer(self, "max_score_samples", 1)
        _integer(self, "max_combined_joints", 0, 6)
        _integer(self, "escape_samples", 0)
        _integer(self, "max_halvings", 0)
        _integer(self, "motion_depth", 0, 16)
        _set(self, "fallback_mode", _fallback_mode(self.fallback_mode, fallback_worker))
        stops = self.escape_stops
        if isinstance(stops, (str, bytes)) or not hasattr(stops, "__iter__"):
            raise InputError(f"escape_stops must be a sequence of times (s), got {stops!r}")
        stops = tuple(stops)
        for s in stops:
            if isinstance(s, bool) or not isinstance(s, numbers.Real) or not 0 <= s < math.inf:
                raise InputError(f"escape_stops must hold finite times >= 0 (s), got {stops!r}")
        _set(self, "escape_stops", tuple(float(s) for s in stops))
        if not isinstance(self.strip, StripParams):
            raise InputError(f"strip must be a StripParams, got {type(self.strip).__name__}")

    def replace(self, **overrides: Any) -> ReplannerParams:
        """A copy with ``overrides`` (field names) replaced, validated.

        Raises:
            UnknownOptionError: a name that is not a field (the message lists the fields).
            InputError: a value out of its range.
        """
        # The mode already holds the worker: never read the deprecated property back.
        return _replace(
            self, overrides, "Replanner option", "fallback_worker", {"fallback_worker": None}
        )


def _fallback_mode(mode: object, worker: object) -> str:
    """The value of ``fallback_mode`` (:data:`FALLBACK_MODES`) from the given one and the
    deprecated ``fallback_worker`` keyword (None: not given), warning on the deprecated forms:
    ("async", w) -> w ("process" when not given); (an asynchronous mode, w) -> w; ("sync", w)
    -> "sync" (the worker never mattered there). A ``fallback_worker`` that changes nothing
    (the one :func:`_worker` reads back, as ``dataclasses.replace`` does) is not warned about.
    """
    if mode == "async":
        warnings.warn(
            'fallback_mode="async" is deprecated: use "process" (or "thread")',
            DeprecationWarning,
            stacklevel=4,
        )
        mode = "process"
    if mode not in FALLBACK_MODES:
        raise UnknownOptionError("fallback_mode", mode, FALLBACK_MODES)
    if worker is None or worker == _worker(str(mode)):
        return str(mode)
    if worker not in ASYNC_FALLBACK_MODES:
        raise UnknownOptionError("fallback_worker", worker, ASYNC_FALLBACK_MODES)
    warnings.warn(
        f"fallback_worker is deprecated: its values are fallback_mode's ({FALLBACK_MODES})",
        DeprecationWarning,
        stacklevel=4,
    )
    return str(mode) if mode == "sync" else str(worker)


def _worker(mode: str) -> str:
    """The deprecated ``fallback_worker`` of ``fallback_mode`` ``mode``: "thread" or "process"
    (what the old default said with "sync")."""
    return "thread" if mode == "thread" else "process"


# The InitVar's default is bound into __init__; its class attribute becomes the read access,
# deprecated (documented, not warned: ``dataclasses.replace`` reads it back).
setattr(  # noqa: B010
    ReplannerParams, "fallback_worker", property(lambda self: _worker(self.fallback_mode))
)


def __getattr__(name: str) -> Any:
    """``FALLBACK_WORKERS``, deprecated: :data:`ASYNC_FALLBACK_MODES`."""
    if name == "FALLBACK_WORKERS":
        warnings.warn(
            "elastic.params.FALLBACK_WORKERS is deprecated: ASYNC_FALLBACK_MODES",
            DeprecationWarning,
            stacklevel=2,
        )
        return ASYNC_FALLBACK_MODES
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_STRIP_FIELDS = frozenset(f.name for f in dataclasses.fields(StripParams))
