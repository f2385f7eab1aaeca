"""The campaign's ``dense`` and ``waits`` families (:mod:`sim.scenarios`), in the pymunk world.

The geometry is checked independently of the generator: the arm's link capsules are rebuilt
from the angles by hand (cumulative sums of cos and sin), and the point-segment distance is the
textbook clamped projection.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bezier.paper import ARM, GOAL, PARK
from elastic.errors import InputError
from elastic.geometry.scene import Circle
from sim.bench.campaign.jobs import FAMILIES, episode_configs
from sim.episode_config import EpisodeConfig, make_world
from sim.scenarios import PARK_TIME


def _joints(q: np.ndarray) -> np.ndarray:
    """``(n + 1, 2)`` the base and the link ends of the paper arm at ``q``, by hand."""
    a = np.cumsum(q)
    steps = np.stack((np.cos(a), np.sin(a)), axis=-1) * np.asarray(ARM.lengths)[:, None]
    return np.vstack((np.zeros(2), np.cumsum(steps, axis=0)))


def _to_arm(q: np.ndarray, c: np.ndarray) -> float:
    """Distance from point ``c`` to the paper arm's link centrelines at ``q``."""
    j = _joints(np.asarray(q, dtype=float))
    best = np.inf
    for a, b in itertools.pairwise(j):
        t = np.clip((c - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(a + t * (b - a) - c)))
    return best


def _straight_sweep_distance(c: np.ndarray) -> float:
    """Distance from ``c`` to the arm over the straight joint path PARK -> GOAL (fine samples)."""
    s = np.linspace(0.0, 1.0, 401)[:, None]
    return min(_to_arm(q, c) for q in np.asarray(PARK) + s * (np.asarray(GOAL) - PARK))


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize(("count", "speed"), [(10, 1.5), (14, 3.5)])
def test_dense_worlds_are_discs_at_the_speed_clear_of_the_arm(
    seed: int, count: int, speed: float
) -> None:
    world = make_world(EpisodeConfig(mode="dense", n_obstacles=count, speed=speed, seed=seed))
    obs = world.snapshot().obstacles
    assert len(obs) == count and all(isinstance(o, Circle) for o in obs)
    np.testing.assert_allclose([np.linalg.norm(o.velocity) for o in obs], speed)
    for o in obs:
        for q in (PARK, GOAL):
            assert _to_arm(np.asarray(q), o.center) - ARM.link_radius >= o.radius + 1.0 - 1e-9


@pytest.mark.parametrize("seed", range(12))
def test_a_waits_disc_blocks_the_way_is_not_announced_and_leaves_out_of_reach(seed: int) -> None:
    world = make_world(EpisodeConfig(mode="waits", n_obstacles=3, speed=2.0, seed=seed))
    first = world.snapshot().obstacles[0]
    assert isinstance(first, Circle) and first.path is None
    np.testing.assert_array_equal(first.velocity, 0.0)
    c, r = first.center, first.radius
    assert _to_arm(np.asarray(PARK), c) - ARM.link_radius >= r + 1.0 - 1e-9  # the start is free
    # On the goal pose, or on the arm at the middle of its straight path: in the way.
    assert min(_to_arm(np.asarray(GOAL), c), _straight_sweep_distance(c)) < r
    reach = float(np.sum(ARM.lengths)) + ARM.link_radius
    left, gone = None, None
    for _ in range(round((PARK_TIME[1] + 12.0) / world.dt)):
        world.step(PARK)
        o = world.snapshot().obstacles[0]
        moved = not np.allclose(o.center, c, atol=1e-12)
        if moved and left is None:
            left = world.time
            assert o.path is None and np.linalg.norm(o.velocity) == pytest.approx(2.0)
        if left is not None and gone is None and np.linalg.norm(o.center) - r > reach:
            gone = world.time
    assert left is not None and PARK_TIME[0] <= left <= PARK_TIME[1] + world.dt
    assert gone is not None  # out of the arm's reach, for good
    np.testing.assert_array_equal(world.snapshot().obstacles[0].velocity, 0.0)


def test_the_families_run_their_own_counts_and_speeds() -> None:
    configs = episode_configs(("moving", "dense", "waits"), (2,), (1.0,), 2, 5, EpisodeConfig())
    for mode, (counts, speeds) in [("moving", ((2,), (1.0,))), *FAMILIES.items()]:
        got = {(c.n_obstacles, c.speed, c.seed) for c in configs if c.mode == mode}
        want = {(n, v, s) for n in counts for v in speeds for s in (5, 6)}
        assert got == want, mode
    assert FAMILIES["dense"][0] == (10, 12, 14) and min(FAMILIES["dense"][1]) == 1.5


def test_waits_needs_a_speed() -> None:
    with pytest.raises(InputError, match="speed must be > 0 for mode 'waits'"):
        EpisodeConfig(mode="waits", speed=0.0)
