"""The campaign controllers' base (:mod:`sim.bench.strategies.base`): one set of input checks and
one goal rule for OpenLoop, ReplanFromScratch, Mppi, FabricsController (on its test double) and
the oracle's WitnessPlayer."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from elastic.errors import InputError, PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene
from sim.bench.oracle.player import WitnessPlayer
from sim.bench.strategies import (
    GOAL_TOLERANCE,
    OpenLoop,
    ReplanFromScratch,
    StrategyController,
)
from sim.bench.strategies.fabrics_peer import FabricsController
from sim.bench.strategies.mppi import Mppi, MppiParams

ARM = PlanarArm((10.0, 7.0), link_radius=0.1)
GOAL = np.array([2.0, 1.3])
AWAY = np.array([np.pi / 2, np.pi / 4])
DT = 0.01
DOUBLE = Path(__file__).with_name("fabrics_double.py")


class _NoPlan:
    def plan(self, start: Any, goal: Any, scene: Any) -> Any:
        raise PlanningError("no path")


BUILDERS: dict[str, Callable[[PlanarArm, Any, float], StrategyController]] = {
    "open-loop": lambda arm, goal, v: OpenLoop(arm, goal, _NoPlan(), v),
    "replan": lambda arm, goal, v: ReplanFromScratch(arm, goal, _NoPlan(), v),
    "mppi": lambda arm, goal, v: Mppi(arm, goal, MppiParams(samples=8, max_joint_speed=v)),
    "fabrics": lambda arm, goal, v: FabricsController(
        arm, goal, max_joint_speed=v, n_obstacles=1, python=sys.executable, script=DOUBLE
    ),
    "witness": lambda arm, goal, v: WitnessPlayer(arm, goal, np.zeros((0, 2)), [0], v),
}


@pytest.fixture(params=sorted(BUILDERS))
def controller(request: pytest.FixtureRequest) -> Iterator[StrategyController]:
    ctrl = BUILDERS[request.param](ARM, GOAL, 1.0)
    yield ctrl
    close = getattr(ctrl, "close", None)
    if close is not None:
        close()


def test_a_new_controller_has_the_counters_and_no_strip(controller: StrategyController) -> None:
    assert isinstance(controller, StrategyController)
    counters = ("breaks", "fallbacks", "fallback_failures", "evasions", "holds")
    assert [getattr(controller, c) for c in counters] == [0] * 5
    assert controller.strip is None and not controller.done and controller.mode == "none"
    assert controller.time == 0.0 and np.array_equal(controller.goal, GOAL)


def test_bad_tick_inputs_are_input_errors_and_cost_no_time(controller: StrategyController) -> None:
    scene = Scene([])
    for q_now, sc, dt in (
        (np.zeros(3), scene, DT),  # wrong joint count
        (np.array([np.nan, 0.0]), scene, DT),
        (AWAY, None, DT),  # not a Scene
        (AWAY, scene, 0.0),
        (AWAY, scene, np.nan),
    ):
        with pytest.raises(InputError):
            controller.step(q_now, sc, dt)  # type: ignore[arg-type]
    assert controller.time == 0.0 and controller.mode == "none"


def test_the_goal_is_reported_once_while_the_arm_rests_there(
    controller: StrategyController,
) -> None:
    """Within the tolerance of the goal (not on it): one ``goal_reached`` at the first tick, the
    arm steps onto the goal (at most ``v dt`` per joint; the witness player keeps to its witness,
    here none: it stays) and stays done; leaving clears it."""
    scene = Scene([Circle((-12.0, -12.0), 1.0)])  # far from the arm
    q = GOAL + 0.5 * GOAL_TOLERANCE
    kinds = []
    for _ in range(3):
        cmd = controller.step(q, scene, DT)
        kinds.append([e.kind for e in cmd.events])
        assert controller.done and cmd.mode == "goal"
        assert np.max(np.abs(cmd.q - q)) <= 1.0 * DT + 1e-12
        np.testing.assert_allclose(cmd.qdot, (cmd.q - q) / DT, rtol=1e-12)
        q = cmd.q
    assert kinds[0] == ["goal_reached"] and kinds[1:] == [[], []]
    expected = GOAL + 0.5 * GOAL_TOLERANCE if isinstance(controller, WitnessPlayer) else GOAL
    np.testing.assert_allclose(q, expected, atol=1e-12)
    assert controller.time == pytest.approx(3 * DT, rel=1e-12)
    controller.step(AWAY, scene, DT)
    assert not controller.done


@pytest.mark.parametrize("name", sorted(BUILDERS))
def test_bad_constructor_arguments_are_input_errors(name: str) -> None:
    build = BUILDERS[name]
    for arm, goal, v in ((None, GOAL, 1.0), (ARM, np.zeros(3), 1.0), (ARM, [np.inf, 0.0], 1.0)):
        with pytest.raises(InputError):
            build(arm, goal, v)  # type: ignore[arg-type]
    with pytest.raises(InputError):
        build(ARM, GOAL, 0.0)  # no joint may move (Mppi: its MppiParams refuses it)
