"""Acceleration and jerk limits end to end: the world counts what an unfiltered command asks
for beyond them, the Replanner's filtered commands ask for nothing beyond them (in a user's own
loop and in an episode, latency included), and an arm without limits runs exactly as before."""

from __future__ import annotations

import numpy as np
import pytest

import sim.world
from bezier.paper import GOAL, PARK
from elastic.control.command_filter import CommandFilter
from elastic.control.replanner import Replanner
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.planners.global_planner import GlobalPlanner
from sim.episode import EpisodeConfig, run_episode
from sim.world import World

DT = 0.01
A, J = 2.0, 20.0
REL = 1e-8


def second_differences(qs: np.ndarray) -> np.ndarray:
    """``(q[k+1] - 2 q[k] + q[k-1]) / dt^2``, at rest before the first row."""
    q = np.vstack((qs[:1], qs))
    return (q[2:] - 2 * q[1:-1] + q[:-2]) / DT**2


def test_world_counts_an_unfiltered_reversal_and_not_a_filtered_one() -> None:
    arm = PlanarArm((10.0, 7.0), max_joint_accel=A, max_joint_jerk=J)
    raw = World(arm, mode="static", n_obstacles=0, dt=DT)
    smooth = World(arm, mode="static", n_obstacles=0, dt=DT)
    filt = CommandFilter(arm, 1.0, q0=smooth.q)
    velocity = np.r_[np.ones(80), -np.ones(80)][:, None] * np.array([1.0, -1.0])
    for v in velocity:
        raw.step(raw.q + v * DT)  # a velocity integrator's command
        out = filt.step(smooth.q, DT, target_velocity=v)
        smooth.step(out.position)
        np.testing.assert_allclose(smooth.q, out.position, atol=1e-15)  # taken as commanded
    assert raw.accel_violations > 0 and raw.jerk_violations > 0
    assert smooth.accel_violations == 0 and smooth.jerk_violations == 0


def test_replanner_in_a_users_loop_gives_commands_within_the_limits() -> None:
    """No world: the user's loop executes the commands exactly; they are within the limits."""
    arm = PlanarArm((10.0, 7.0), max_joint_accel=A, max_joint_jerk=J)
    planner = GlobalPlanner(arm, resolution_deg=5.0)
    rp = Replanner(arm, GOAL, planner, None, lookahead=None)
    q, qs = np.array(PARK, dtype=float), [np.array(PARK, dtype=float)]
    for _ in range(300):
        q = rp.step(q, Scene([]), DT).q
        qs.append(q)
    acc = second_differences(np.array(qs))
    jerk = np.diff(np.vstack((np.zeros((1, 2)), acc)), axis=0) / DT
    assert np.abs(acc).max() <= A * (1 + REL)
    assert np.abs(jerk).max() <= J * (1 + REL)
    assert rp.done
    np.testing.assert_allclose(q, GOAL, atol=rp.params.goal_tolerance)


@pytest.fixture
def taken(monkeypatch: pytest.MonkeyPatch) -> list[np.ndarray]:
    """Every configuration the world takes, in order."""
    out: list[np.ndarray] = []
    step = sim.world.World.step

    def recording(self: World, *args: object, **kwargs: object) -> None:
        step(self, *args, **kwargs)  # type: ignore[arg-type]
        out.append(self.q)

    monkeypatch.setattr(sim.world.World, "step", recording)
    return out


@pytest.mark.parametrize("latency", ["none", 0.025])
def test_episode_under_limits_has_no_violation_and_no_contact(
    taken: list[np.ndarray], latency: str | float
) -> None:
    """A moving-obstacle episode under accel 2: zero violations and contacts; with a latency of
    2.5 ticks the arm brakes while each command is computed, still within the limits."""
    config = EpisodeConfig(mode="moving", duration=3.0, latency=latency, seed=3, max_joint_accel=A)
    r = run_episode(config)
    assert r.accel_violations == 0 and r.jerk_violations == 0
    assert r.contacts == 0
    assert r.to_json()["accel_violations"] == 0
    park = np.asarray(PARK, dtype=float)
    acc = second_differences(np.vstack((park, np.array(taken))))
    assert np.abs(acc).max() <= A * (1 + 1e-6)
    assert r.path_length > 0.5  # it moved


def test_no_limits_leave_every_command_as_the_controller_gave_it(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Without limits (None, the default) nothing filters or clamps: the replanner has no
    rate-limited commands, and the world takes every command the controller returned, bit for
    bit (today's velocity integrator)."""
    from sim.episode import elastic_controller

    commanded: list[np.ndarray] = []
    built: list[Replanner] = []

    def factory(arm, goal, config):  # type: ignore[no-untyped-def]
        ctrl = elastic_controller(arm, goal, config)
        built.append(ctrl)
        step = ctrl.step

        def spy(q, scene, dt):  # type: ignore[no-untyped-def]
            cmd = step(q, scene, dt)
            commanded.append(np.array(cmd.q))
            return cmd

        monkeypatch.setattr(ctrl, "step", spy)
        return ctrl

    taken: list[np.ndarray] = []
    world_step = sim.world.World.step

    def recording(self: World, *args: object, **kwargs: object) -> None:
        world_step(self, *args, **kwargs)  # type: ignore[arg-type]
        taken.append(self.q)

    monkeypatch.setattr(sim.world.World, "step", recording)
    config = EpisodeConfig(mode="moving", duration=1.5, latency="none", seed=3)
    r = run_episode(config, controller_factory=factory)
    assert len(taken) == len(commanded) == r.ticks == 150
    assert all(not c.arm.rate_limited and c._limits is None for c in built)
    assert np.array_equal(np.array(taken), np.array(commanded))
    assert r.accel_violations == 0 and r.jerk_violations == 0
    assert r.path_length > 0.5  # it moved
