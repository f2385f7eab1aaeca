"""Tests of sim.arms: the arms an episode runs, their shuttle ends, and the limit-violation count.

The presets' ends are checked independently: inside the limits, clear of the arm itself by
brute-force sampling of the capsules, and clear of every obstacle of the seeded layouts in the
world. An episode with a controller double that drives past a limit counts every tick outside.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from elastic.errors import InputError
from elastic.geometry.arm import PRESETS
from sim.arms import make_arm, parse_limits, parse_radius, shuttle_ends
from sim.episode import EpisodeConfig, make_world, run_episode
from sim.scenarios import MODES


def _self_gap(arm, q, m: int = 300) -> float:
    """Least distance between sampled points of non-adjacent centrelines, minus the radii."""
    a, b = arm.segments(q)
    s = np.linspace(0, 1, m)[:, None]
    best = math.inf
    for i, j in arm.self_pairs.tolist():
        pi, pj = a[i] + s * (b[i] - a[i]), a[j] + s * (b[j] - a[j])
        d = np.sqrt(((pi[:, None] - pj[None]) ** 2).sum(-1)).min()
        best = min(best, d - arm.link_radii[i] - arm.link_radii[j])
    return best


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_ends_are_inside_the_limits_and_free_of_the_arm_itself(name):
    arm = make_arm(name)
    park, goal = shuttle_ends(name, arm)
    assert arm.within_limits(np.stack((park, goal))).all()
    for q in (park, goal):
        assert _self_gap(arm, q) > 1.0  # far from folding onto itself (inf for 2 links)
    assert not np.allclose(park, goal)


@pytest.mark.parametrize("name", ["3link", "5link", "7link"])
@pytest.mark.parametrize("mode", MODES)
def test_preset_ends_are_clear_of_the_seeded_layouts(name, mode):
    for seed in range(3):
        config = EpisodeConfig(
            arm=name, mode=mode, seed=seed, speed=1.5 if mode != "static" else 0.0
        )
        world = make_world(config)
        arm = make_arm(name)
        park, goal = shuttle_ends(name, arm)
        scene = world.snapshot()
        # "waits" parks a disc on the goal pose or in the corridor on purpose: its start is clear.
        ends = (park,) if mode == "waits" else (park, goal)
        assert np.all(scene.clearance(arm, np.stack(ends)) > 0)


def test_make_arm_presets_overrides_and_lengths():
    paper = make_arm("paper")
    np.testing.assert_array_equal(paper.lengths, [10.0, 7.0])
    assert paper.link_radius == 0.1 and not paper.has_limits  # the demo's links, as before
    three = make_arm("3link")
    np.testing.assert_array_equal(three.link_radii, PRESETS["3link"].link_radii)
    assert three.joint_limits == PRESETS["3link"].joint_limits and three.self_collision
    thin = make_arm("3link", 0.05, ((-1.0, 1.0), None, (-2.0, 2.0)))
    assert thin.link_radius == 0.05 and thin.joint_limits == ((-1.0, 1.0), None, (-2.0, 2.0))
    custom = make_arm("8,6,4")
    np.testing.assert_array_equal(custom.lengths, [8.0, 6.0, 4.0])
    assert custom.self_collision and not custom.has_limits


@pytest.mark.parametrize(
    ("call", "start"),
    [
        (lambda: make_arm("4link"), "arm must be a preset"),
        (lambda: make_arm("8,-6"), "arm must be a preset"),
        (lambda: make_arm("8,6", (0.1, 0.1, 0.1)), "link_radius"),
        (lambda: make_arm("8,6", -0.2), "link_radius"),
        (lambda: make_arm("8,6", None, ((0.0, 1.0),)), "joint_limits"),
        (lambda: make_arm("8,6", None, ((1.0, 0.0), None)), "joint_limits of joint 0"),
        (lambda: parse_radius("0.1,x"), "link_radius"),
        (lambda: parse_limits("0:1,2"), "joint_limits"),
        (lambda: parse_limits("a:b"), "joint_limits"),
        (lambda: shuttle_ends("8,6", make_arm("8,6", None, ((0.0, 1.0), None))), "joint_limits"),
    ],
)
def test_bad_arm_options_raise_input_errors_naming_the_option(call, start):
    with pytest.raises(InputError) as exc:
        call()
    assert str(exc.value).startswith(start)


def test_parsing():
    assert parse_radius("0.2") == 0.2 and parse_radius("0.2,0.1") == (0.2, 0.1)
    assert parse_limits("-1:1,:,none,0:2.5") == ((-1.0, 1.0), None, None, (0.0, 2.5))


def test_a_custom_arm_whose_ends_collide_with_itself_is_refused():
    with pytest.raises(InputError, match="collides with itself"):
        EpisodeConfig(arm="2,1,3", link_radius=1.0)


class PastTheLimit:
    """A controller double: drives joint 1 at full speed upward forever (past its limit)."""

    def __init__(self, arm, goal, config):
        self.limit = config.max_joint_speed
        self.done = False
        self.strip = None
        self.breaks = self.fallbacks = self.fallback_failures = self.evasions = self.holds = 0

    def step(self, q_now, scene, dt):
        q = np.array(q_now, dtype=float)
        q[1] += self.limit * dt
        return SimpleNamespace(q=q, qdot=(q - q_now) / dt, events=[], clearance=math.nan)


def test_ticks_outside_the_limits_are_counted():
    config = EpisodeConfig(arm="3link", mode="static", n_obstacles=0, duration=3.0, rate=20.0)
    result = run_episode(config, controller_factory=PastTheLimit)
    park = shuttle_ends("3link", make_arm("3link"))[0]
    upper = make_arm("3link").upper[1]
    inside = math.floor((upper - park[1]) / (config.max_joint_speed * config.dt))
    assert result.limit_violations == result.ticks - inside
    assert result.to_json()["limit_violations"] == result.limit_violations
    paper = run_episode(EpisodeConfig(mode="static", n_obstacles=0, duration=1.0, rate=20.0),
                        controller_factory=PastTheLimit)  # fmt: skip
    assert paper.limit_violations == 0  # no limits: nothing to violate


class Folding(PastTheLimit):
    """A controller double: folds the elbows of an unlimited 3-link arm at full speed (link 3
    swings back through link 1)."""

    def step(self, q_now, scene, dt):
        q = np.array(q_now, dtype=float)
        q[1:] += self.limit * dt
        return SimpleNamespace(q=q, qdot=(q - q_now) / dt, events=[], clearance=math.nan)


def _segment_gap(a, b, c, d):
    """Distance between segments ab and cd (dense samples of one against the other)."""
    s = np.linspace(0.0, 1.0, 2001)[:, None]
    p = a + s * (b - a)
    t = np.clip(((p - c) @ (d - c)) / ((d - c) @ (d - c)), 0.0, 1.0)[:, None]
    return float(np.linalg.norm(p - (c + t * (d - c)), axis=1).min())


def test_ticks_with_the_arm_touching_itself_are_counted():
    config = EpisodeConfig(arm="8,6,5", mode="static", n_obstacles=0, duration=3.0, rate=20.0)
    arm = make_arm(config.arm)
    assert arm.self_collision and not arm.has_limits
    result = run_episode(config, controller_factory=Folding)
    q = np.array(shuttle_ends(config.arm, arm)[0], dtype=float)
    touching = 0
    for _ in range(result.ticks):  # the same motion, checked by hand: links 1 and 3
        q[1:] += config.max_joint_speed * config.dt
        j = arm.fk(q)
        radii = arm.link_radii
        touching += _segment_gap(j[0], j[1], j[2], j[3]) <= radii[0] + radii[2] + 1e-3
    assert result.self_collisions > 0
    assert abs(result.self_collisions - touching) <= 1  # the sampled distance's rounding
    assert result.to_json()["self_collisions"] == result.self_collisions


@pytest.mark.parametrize("name", ["3link", "5link", "7link"])
def test_the_elastic_controller_keeps_a_preset_inside_its_limits(name):
    config = EpisodeConfig(arm=name, mode="moving", n_obstacles=3, duration=4.0, rate=50.0)
    result = run_episode(config)
    assert result.limit_violations == 0
    assert result.goals_reached >= 1
