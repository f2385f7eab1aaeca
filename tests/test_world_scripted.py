"""Scripted obstacles in the pymunk world: prediction from the first snapshot is exact.

The world moves scripted obstacles as kinematic bodies along their scripts; the snapshot gives
each its remaining route as its path. Running the world and comparing every obstacle's position
at later ticks with ``Scene.predict`` of the first snapshot checks the whole chain (script,
kinematic driving, snapshot paths, the scene's prediction).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from rerun.chunk import RrdReader

from bezier.paper import ARM, GOAL, PARK
from elastic.errors import InputError
from elastic.geometry.scene import Circle, Polygon, Scene
from sim import schema
from sim.dynamic import main
from sim.obstacle_spec import Script
from sim.world import World

PARK_A, GOAL_A = np.array(PARK), np.array(GOAL)


def _commands(n: int) -> np.ndarray:
    """PARK -> GOAL -> PARK over ``n`` ticks (the arm moves: scripted bodies ignore it)."""
    s = np.abs(np.linspace(-1.0, 1.0, n))[:, None]
    return GOAL_A + s * (PARK_A - GOAL_A)


def _positions(scene: Scene) -> list[np.ndarray]:
    return [o.vertices if isinstance(o, Polygon) else o.center for o in scene.obstacles]


def _gap(a: list[np.ndarray], b: list[np.ndarray]) -> float:
    return max(float(np.abs(x - y).max()) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("seed", [0, 3])
def test_prediction_from_the_first_snapshot_matches_the_scripted_world(seed: int) -> None:
    world = World(ARM, mode="scripted", n_obstacles=5, seed=seed, speed=2.0, polygons=0.5)
    first = world.snapshot()
    assert all(o.path is not None for o in first.obstacles)
    straight = Scene(
        Circle(o.center, o.radius, o.velocity)
        if isinstance(o, Circle)
        else Polygon(o.vertices, o.velocity)
        for o in first.obstacles
    )
    worst, worst_straight = 0.0, 0.0
    for k, q in enumerate(_commands(1500), start=1):  # 15 s: legs, pauses, turns
        world.step(q)
        if k % 10:
            continue
        now = [
            s.vertices if s.vertices is not None else s.position for s in world.obstacle_states()
        ]
        predicted = _positions(first.predict(world.time))
        worst = max(worst, _gap(now, predicted))
        worst_straight = max(worst_straight, _gap(now, _positions(straight.predict(world.time))))
    assert worst < 1e-9
    assert worst_straight > 1.0  # the routes turn: constant velocity would be far off


def test_a_given_obstacle_with_a_path_is_driven_along_it() -> None:
    """A path given to the world is its script; past its end the last velocity is kept."""
    c = Circle((10.0, 10.0), 1.0, path=([0.5, 1.25], [(11.0, 10.0), (11.0, 8.5)]))
    world = World(ARM, obstacles=[c], dt=0.05)
    for k in range(1, 41):
        world.step(PARK_A)
        want = c.moved(world.time).center
        np.testing.assert_allclose(world.obstacle_states()[0].position, want, atol=1e-12)
        snap = world.snapshot().obstacles[0]
        np.testing.assert_allclose(snap.velocity, c.moved(world.time).velocity, atol=1e-12)
        assert (snap.path is None) == (world.time >= 1.25 - 1e-12), k
    np.testing.assert_allclose(world.obstacle_states()[0].position, (11.0, 8.5 - 2.0 * 0.75))
    assert world.nominal_speeds[0] == pytest.approx(2.0)


def test_a_scripted_obstacle_through_the_arm_is_a_contact_and_is_not_deflected() -> None:
    mid = ARM.fk(PARK_A)
    c = 0.5 * (mid[1] + mid[2])  # link 1's midpoint at PARK
    normal = np.array([-(mid[2] - mid[1])[1], (mid[2] - mid[1])[0]])
    normal /= np.linalg.norm(normal)
    start, end = c + 4.0 * normal, c - 4.0 * normal
    world = World(ARM, obstacles=[Circle(start, 0.8, path=([2.0], [end]))])
    for _ in range(200):
        world.step(PARK_A)
    assert any(x.obstacle == 0 and x.link == 1 for x in world.contacts)
    np.testing.assert_allclose(world.obstacle_states()[0].position, end, atol=1e-12)


def test_scripted_runs_are_deterministic() -> None:
    runs = []
    for _ in range(2):
        w = World(ARM, mode="scripted", n_obstacles=4, seed=7)
        for q in _commands(300):
            w.step(q)
        runs.append([o.center.tolist() for o in w.snapshot().obstacles])
    assert runs[0] == runs[1]


def test_a_scripted_route_loops() -> None:
    s = Script(np.array([0.0, 1.0, 3.0]), np.array([(0.0, 0.0), (2.0, 0.0), (0.0, 0.0)]), True)
    np.testing.assert_allclose(s.position(0.5), (1.0, 0.0))
    np.testing.assert_allclose(s.position(3.5), (1.0, 0.0))
    np.testing.assert_allclose(s.position(5.0), (1.0, 0.0))
    assert s.speed == pytest.approx(2.0)
    v, path = s.remaining(2.0)
    np.testing.assert_allclose(v, (-1.0, 0.0))
    assert path is not None and path.end >= 3.0  # at least a lap ahead
    np.testing.assert_allclose(path.at(1.5), np.array(s.position(3.5)) - s.position(2.0))


@pytest.mark.parametrize(
    ("times", "centers", "loop"),
    [
        ([0.0], [(0, 0)], False),
        ([0.5, 1.0], [(0, 0), (1, 1)], False),
        ([0.0, 1.0, 1.0], [(0, 0), (1, 1), (2, 2)], False),
        ([0.0, 1.0], [(0, 0), (1, 1)], True),
        ([0.0, 1.0], [(0, 0), (1, np.nan)], False),
    ],
)
def test_invalid_scripts_raise_input_error(times: list, centers: list, loop: bool) -> None:
    with pytest.raises(InputError):
        Script(np.array(times), np.array(centers, dtype=float), loop)


def test_scripted_mode_needs_a_speed() -> None:
    with pytest.raises(InputError, match="speed > 0"):
        World(ARM, mode="scripted", speed=0.0)


def test_the_demo_runs_the_scripted_mode(tmp_path, monkeypatch, capsys) -> None:
    """``python -m sim.dynamic --obstacles scripted``, recorded: the predicted paths are in it."""
    monkeypatch.chdir(tmp_path)
    rrd, summary = tmp_path / "s.rrd", tmp_path / "s.json"
    argv = ["--obstacles", "scripted", "--duration", "0.5", "--latency", "none"]
    assert main([*argv, "--save", str(rrd), "--summary", str(summary)]) in (0, 1)
    assert "scripted, 4 obstacles" in capsys.readouterr().out
    assert json.loads(summary.read_text())["ticks"] == 50
    entities = {c.entity_path for c in RrdReader(rrd).store().schema().component_columns()}
    assert {f"/{schema.prediction_path(i)}" for i in range(4)} <= entities
