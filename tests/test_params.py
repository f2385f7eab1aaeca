"""StripParams and ReplannerParams: validation on construction, typed errors, one speed limit,
one fallback mode (the old spellings deprecated)."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

import elastic.params
from elastic.errors import InputError, UnknownOptionError
from elastic.geometry.arm import PlanarArm
from elastic.params import ASYNC_FALLBACK_MODES, FALLBACK_MODES, ReplannerParams, StripParams
from elastic.planners.trajectory import Trajectory
from elastic.strip.elastic_strip import ElasticStrip
from elastic.strip.status import BLOCKED_AHEAD, BROKEN_REASONS, STATUS_REASONS

ARM = PlanarArm((10.0, 7.0))
PARK = np.array([np.pi / 2, np.pi / 4])
GOAL = np.array([3 * np.pi / 4, np.pi / 2])


def _line(n: int) -> Trajectory:
    return Trajectory(np.linspace(PARK, GOAL, n))


# ---------------------------------------------------------------------------------- StripParams
@pytest.mark.parametrize(
    "bad",
    [
        {"repulsion_gain": -1.0},
        {"contraction_gain": -0.1},
        {"posture_gain": float("nan")},
        {"influence_distance": 0.0},
        {"max_step": -0.1},
        {"sweeps": -1},
        {"sweeps": 2.5},
        {"bubble_overlap": 1.5},
        {"max_nodes": 1},
        {"safety_margin": -1.0},
        {"predict": "yes"},
        {"step_growth": 0.9},
        {"min_step_factor": 0.0},
        {"min_step_factor": 1.5},
        {"influence_distance": math.inf},
        {"repulsion_gain": "0.1"},
        {"max_nodes": True},
    ],
)
def test_params_validation_rejects_bad_values(bad: dict) -> None:
    with pytest.raises(InputError):
        StripParams(**bad)
    with pytest.raises(InputError):
        ElasticStrip(ARM, _line(5), **bad)


@pytest.mark.parametrize("bad", [-0.5, float("nan"), "1", True])
def test_prediction_horizon_validation(bad) -> None:
    with pytest.raises(InputError, match="prediction_horizon"):
        StripParams(prediction_horizon=bad)
    assert StripParams(prediction_horizon=np.inf).prediction_horizon == np.inf
    assert StripParams().prediction_horizon == pytest.approx(1.0)
    assert set(STATUS_REASONS) == {*BROKEN_REASONS, BLOCKED_AHEAD}


def test_strip_params_store_plain_numbers() -> None:
    p = StripParams(influence_distance=np.float32(2.5), sweeps=np.int64(3), predict=np.bool_(False))
    assert type(p.influence_distance) is float and p.influence_distance == 2.5
    assert type(p.sweeps) is int and p.sweeps == 3
    assert p.predict is False


def test_strip_params_replace_names_the_fields() -> None:
    p = StripParams().replace(sweeps=4)
    assert p.sweeps == 4 and p == dataclasses.replace(StripParams(), sweeps=4)
    with pytest.raises(UnknownOptionError) as info:
        StripParams().replace(sweep=4)
    assert info.value.valid == tuple(f.name for f in dataclasses.fields(StripParams))
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.sweeps = 1  # type: ignore[misc]


# ------------------------------------------------------------------------------ ReplannerParams
@pytest.mark.parametrize(
    "bad",
    [
        {"max_joint_speed": 0.0},
        {"max_joint_speed": math.inf},
        {"goal_tolerance": 0.0},
        {"slow_distance": math.nan},
        {"min_speed_fraction": 0.0},
        {"min_speed_fraction": 1.5},
        {"evade_distance": -0.1},
        {"evade_horizon": -1.0},
        {"max_score_samples": 0},
        {"max_combined_joints": 7},
        {"max_combined_joints": -1},
        {"escape_horizon": math.nan},
        {"escape_samples": -1},
        {"escape_samples": 1.5},
        {"escape_stops": (0.3, -0.1)},
        {"escape_stops": (math.inf,)},
        {"escape_stops": 0.3},
        {"escape_stops": "0.3"},
        {"keep_tolerance": -0.1},
        {"resume_factor": 0.5},
        {"retry_interval": -1.0},
        {"margin": -0.1},
        {"max_halvings": 1.5},
        {"max_halvings": True},
        {"motion_depth": 17},
        {"strip": "fast"},
        {"goal_tolerance": "0.01"},
    ],
)
def test_replanner_params_reject_bad_values(bad: dict) -> None:
    with pytest.raises(InputError, match=next(iter(bad))):
        ReplannerParams(**bad)


def test_replanner_params_defaults_are_valid_and_documented() -> None:
    """Every field has a default and appears in the class docstring with its unit or range."""
    p = ReplannerParams()
    doc = ReplannerParams.__doc__ or ""
    for f in dataclasses.fields(ReplannerParams):
        assert f"{f.name}:" in doc, f.name
    assert p.escape_stops == (0.3, 0.6) and isinstance(p.strip, StripParams)
    doc = StripParams.__doc__ or ""
    for f in dataclasses.fields(StripParams):
        assert f"{f.name}:" in doc, f.name


def _travel_time(strip: ElasticStrip) -> float:
    """s to the goal at the strip's speed limit, from its nodes (independent of its times)."""
    steps = np.abs(np.diff(strip.configs, axis=0)).max(axis=1)
    return float(steps.sum() / strip.max_joint_speed)


def test_the_joint_speed_limit_is_one_value() -> None:
    """The limit is a field of ReplannerParams only; a strip takes it as its own argument."""
    assert "max_joint_speed" in {f.name for f in dataclasses.fields(ReplannerParams)}
    assert "max_joint_speed" not in {f.name for f in dataclasses.fields(StripParams)}
    slow = ElasticStrip(ARM, _line(5), max_joint_speed=0.5)
    assert slow.max_joint_speed == 0.5 and ElasticStrip(ARM, _line(5)).max_joint_speed == 1.0
    # t_N = sum_j |q_{j+1} - q_j|_inf / v: the straight line's largest joint change, 90 deg.
    assert slow.times[-1] == pytest.approx(np.pi / 4 / 0.5) == pytest.approx(_travel_time(slow))
    assert ReplannerParams().strip == StripParams()


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan, "1", True])
def test_a_strip_rejects_a_bad_joint_speed_limit(bad) -> None:
    with pytest.raises(InputError, match="max_joint_speed"):
        ElasticStrip(ARM, _line(5), max_joint_speed=bad)


def test_strip_params_max_joint_speed_is_deprecated_and_still_times_a_strip() -> None:
    """For one release StripParams(max_joint_speed=...) warns and a strip built on those params
    without its own limit uses it (carried by replace); the strip's argument wins."""
    with pytest.warns(DeprecationWarning, match=r"ElasticStrip\(arm, trajectory"):
        legacy = StripParams(sweeps=1, max_joint_speed=0.5)
    assert legacy == StripParams(sweeps=1) and legacy.max_joint_speed == 0.5
    assert ElasticStrip(ARM, _line(5), legacy).max_joint_speed == 0.5
    with pytest.warns(DeprecationWarning):
        assert ElasticStrip(ARM, _line(5), legacy, sweeps=2).max_joint_speed == 0.5
    assert ElasticStrip(ARM, _line(5), legacy, max_joint_speed=2.0).max_joint_speed == 2.0
    with pytest.warns(DeprecationWarning), pytest.raises(InputError, match="max_joint_speed"):
        StripParams(max_joint_speed=0.0)
    assert StripParams().max_joint_speed is None


def test_fallback_mode_is_one_field() -> None:
    assert FALLBACK_MODES == ("sync", "process", "thread")
    assert ASYNC_FALLBACK_MODES == ("process", "thread")
    assert "fallback_worker" not in {f.name for f in dataclasses.fields(ReplannerParams)}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the current spellings warn about nothing
        for mode in FALLBACK_MODES:
            p = ReplannerParams(fallback_mode=mode)
            assert p.fallback_mode == mode
            assert p.replace(goal_tolerance=0.01).fallback_mode == mode
            assert dataclasses.replace(p, goal_tolerance=0.01).fallback_mode == mode
    with pytest.raises(UnknownOptionError, match="thread") as info:
        ReplannerParams(fallback_mode="fork")
    assert info.value.valid == FALLBACK_MODES


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ({"fallback_mode": "async"}, "process"),
        ({"fallback_mode": "async", "fallback_worker": "thread"}, "thread"),
        ({"fallback_mode": "async", "fallback_worker": "process"}, "process"),
        ({"fallback_mode": "process", "fallback_worker": "thread"}, "thread"),
        ({"fallback_worker": "thread"}, "sync"),  # the worker never mattered in sync mode
    ],
)
def test_the_old_fallback_spellings_map_to_the_mode_with_a_warning(old, new) -> None:
    with pytest.warns(DeprecationWarning, match="deprecated"):
        p = ReplannerParams(**old)
    assert p.fallback_mode == new
    assert p.fallback_worker == ("thread" if new == "thread" else "process")


def test_the_old_fallback_worker_keyword_works_in_replace() -> None:
    with pytest.warns(DeprecationWarning, match="fallback_worker"):
        p = ReplannerParams(fallback_mode="process").replace(fallback_worker="thread")
    assert p.fallback_mode == "thread"
    with pytest.warns(DeprecationWarning), pytest.raises(UnknownOptionError, match="process"):
        ReplannerParams(fallback_mode="async", fallback_worker="fork")
    with pytest.warns(DeprecationWarning, match="ASYNC_FALLBACK_MODES"):
        assert elastic.params.FALLBACK_WORKERS == ASYNC_FALLBACK_MODES


def test_replanner_params_replace_lists_valid_names() -> None:
    p = ReplannerParams().replace(escape_horizon=2.0, keep_tolerance=0.0)
    assert p.escape_horizon == 2.0 and p.keep_tolerance == 0.0
    with pytest.raises(UnknownOptionError) as info:
        ReplannerParams().replace(speed=2.0)
    assert info.value.valid == tuple(f.name for f in dataclasses.fields(ReplannerParams))
    # A strip field at the top level names where it belongs.
    with pytest.raises(UnknownOptionError, match=r"strip=StripParams\(sweeps=\.\.\.\)"):
        ReplannerParams().replace(sweeps=1)
    with pytest.raises(InputError):
        ReplannerParams().replace(escape_samples=-2)
