"""Tests of sim.world: determinism, contacts against a dense oracle, snapshots against pymunk,
constant speeds, the box and the pedestal, seeded placement and the crossing layout."""

from __future__ import annotations

import numpy as np
import pymunk
import pytest

from bezier.paper import ARM, GOAL, PARK
from elastic.errors import InputError, UnknownOptionError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from sim.bodies import LINK, OBSTACLE
from sim.scenarios import MODES
from sim.world import World
from tests import oracle

PARK_A, GOAL_A = np.array(PARK), np.array(GOAL)
# Three links of three thicknesses, held straight along +x: link k spans x in [0, 7], [7, 13],
# [13, 17] (the world builds each link at its own radius, not the thickest one).
THIN = PlanarArm((7.0, 6.0, 4.0), link_radius=(0.3, 0.1, 0.05))
STRAIGHT = np.zeros(3)
SQUARE = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])  # a disc's axis extremes


def straight(n_steps: int, a=PARK_A, b=GOAL_A) -> np.ndarray:
    """``(n_steps, 2)`` configurations from just after ``a`` to ``b`` (the commands of a run)."""
    s = np.arange(1, n_steps + 1)[:, None] / n_steps
    return a + s * (b - a)


def there_and_back(n_steps: int) -> np.ndarray:
    half = straight(n_steps // 2)
    return np.concatenate((half, straight(n_steps - n_steps // 2, GOAL_A, PARK_A)))


def pymunk_obstacles(world: World) -> list[pymunk.Shape]:
    """Obstacle shapes straight from the pymunk space, in the order they were added."""
    return [s for s in world.space.shapes if s.collision_type == OBSTACLE]


def state_arrays(world: World) -> np.ndarray:
    return np.array([(*s.body.position, *s.body.velocity) for s in pymunk_obstacles(world)])


def test_same_seed_same_commands_identical_runs():
    runs = []
    for _ in range(2):
        w = World(ARM, mode="crossing", n_obstacles=8, seed=11, polygons=0.5)
        states = []
        for k, q in enumerate(there_and_back(400)):
            w.step(q)
            if k % 25 == 0:
                sc = w.snapshot()
                states.append([np.concatenate((o.center, o.velocity)) for o in sc.obstacles])
        runs.append(
            (np.array(states), [(c.time, c.link, c.obstacle, *c.point) for c in w.contacts])
        )
    assert len(runs[0][1]) > 0, "the crossing layout should touch the arm in this run"
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1]


def test_different_seeds_differ():
    a = World(ARM, n_obstacles=4, seed=0).snapshot()
    b = World(ARM, n_obstacles=4, seed=1).snapshot()
    assert not np.allclose([o.center for o in a.obstacles], [o.center for o in b.obstacles])


def _path_times(n_steps: int, dt: float) -> np.ndarray:
    return np.concatenate(([PARK_A], straight(n_steps))), dt * np.arange(n_steps + 1)


@pytest.mark.parametrize("shape", ["circle", "polygon"])
def test_link_driven_through_obstacle_registers_contact(shape):
    # An obstacle centred on link 1's midpoint at the path's middle configuration.
    mid = ARM.fk(0.5 * (PARK_A + GOAL_A))
    c = 0.5 * (mid[1] + mid[2])
    if shape == "circle":
        obstacle: Circle | Polygon = Circle(c, 1.0)
    else:
        obstacle = Polygon(c + np.array([[-0.8, -0.8], [0.8, -0.8], [0.8, 0.8], [-0.8, 0.8]]))
    world = World(ARM, mode="static", obstacles=[obstacle])
    phys = PlanarArm(ARM.lengths, link_radius=world.link_radius)
    configs, times = _path_times(100, world.dt)
    assert oracle.clearance_dense(phys, Scene([obstacle]), PARK_A) > 0.5
    hit = oracle.first_collision(phys, Scene([obstacle]), configs, times)
    assert hit is not None
    for q in configs[1:]:
        world.step(q)
    assert world.contacts, "driving a link through the obstacle must log a contact"
    first = world.contacts[0]
    assert first.obstacle == 0 and first.link == hit.link
    # The oracle samples joints every 0.2 deg (the tip moves ~0.06 per sample, ~1.5 ms here).
    assert abs(first.time - hit.time) <= 0.01
    assert np.linalg.norm(first.point - hit.point) < 0.3
    assert all(0 <= c.time <= world.time for c in world.contacts)
    # The arm pushed the obstacle (it is dynamic) but a static obstacle is kept at rest.
    after = world.snapshot().obstacles[0]
    assert not np.allclose(after.center, obstacle.center)
    np.testing.assert_array_equal(after.velocity, [0.0, 0.0])


def test_clear_path_registers_no_contact():
    # Obstacles far from the PARK -> GOAL sweep (the paper's fig. 5 corners, right side) and a
    # moving one that stays away from the arm; link 0 always sits inside the pedestal.
    obstacles = [Circle((12, 12), 2.0), Circle((12, -12), 2.0), Circle((-12, -12), 2.0)]
    obstacles.append(Polygon([[17, -5], [19, -5], [19, -3], [17, -3]], velocity=(0.0, 0.5)))
    world = World(ARM, obstacles=obstacles)
    phys = PlanarArm(ARM.lengths, link_radius=world.link_radius)
    configs, times = _path_times(200, world.dt)
    assert oracle.min_clearance_dense(phys, Scene(obstacles), configs, times) > 0.5
    for q in configs[1:]:
        world.step(q)
    assert world.contacts == []


def test_links_arrive_at_commanded_pose():
    world = World(ARM, mode="static", n_obstacles=0)
    for q in straight(50):
        world.step(q)
        a, b = world.link_segments()
        joints = oracle.forward_kinematics(ARM.lengths, q)
        np.testing.assert_allclose(a, joints[:-1], atol=1e-9)
        np.testing.assert_allclose(b, joints[1:], atol=1e-9)
    assert world.time == pytest.approx(50 * world.dt)
    np.testing.assert_array_equal(world.q, GOAL_A)
    np.testing.assert_allclose(world.qdot, (GOAL_A - PARK_A) / (50 * world.dt))


def test_snapshot_matches_pymunk_state():
    world = World(ARM, mode="moving", n_obstacles=8, seed=5, polygons=0.6)
    for q in there_and_back(150):
        world.step(q)
    shapes = pymunk_obstacles(world)
    scene = world.snapshot()
    assert len(scene) == len(shapes) == 8
    assert any(isinstance(o, Polygon) for o in scene.obstacles)
    for o, shape in zip(scene.obstacles, shapes, strict=True):
        body = shape.body
        np.testing.assert_allclose(o.velocity, tuple(body.velocity), rtol=0, atol=1e-12)
        if isinstance(o, Circle):
            assert isinstance(shape, pymunk.Circle)
            np.testing.assert_allclose(o.center, tuple(body.position), atol=1e-12)
            assert o.radius == pytest.approx(shape.radius)
        else:
            assert isinstance(shape, pymunk.Poly)
            world_v = np.array([tuple(body.local_to_world(v)) for v in shape.get_vertices()])
            assert world_v.shape == o.vertices.shape
            gap = np.linalg.norm(o.vertices[:, None] - world_v[None], axis=-1).min(axis=1)
            assert gap.max() < 1e-9
            # The snapshot's polygons are valid: re-validating them changes nothing.
            np.testing.assert_array_equal(Polygon(o.vertices).vertices, o.vertices)
    states = world.obstacle_states()
    np.testing.assert_array_equal([s.position for s in states], state_arrays(world)[:, :2])
    for st, o in zip(states, scene.obstacles, strict=True):
        np.testing.assert_array_equal(
            st.vertices if st.vertices is not None else o.center,
            o.vertices if isinstance(o, Polygon) else st.position,
        )


@pytest.mark.parametrize("mode", ["moving", "crossing", "mixed"])
def test_speeds_constant_and_obstacles_stay_in_box(mode):
    world = World(ARM, mode=mode, n_obstacles=8, seed=2, speed=3.0)
    nominal = world.nominal_speeds
    box, (_, ped_r) = world.box, world.pedestal
    pedestal = PlanarArm([1e-9], link_radius=ped_r)  # a disc at the origin, for the oracle
    dirs0 = np.array([o.velocity for o in world.snapshot().obstacles])
    for k, q in enumerate(np.concatenate([there_and_back(300)] * 3)):
        world.step(q)
        st = state_arrays(world)
        np.testing.assert_allclose(np.hypot(st[:, 2], st[:, 3]), nominal, rtol=1e-9, atol=1e-12)
        if k % 5:
            continue
        scene = world.snapshot()
        for o in scene.obstacles:
            pts = o.vertices if isinstance(o, Polygon) else o.center + o.radius * SQUARE
            assert np.all(np.abs(pts) <= box + 0.02)
        assert oracle.clearance_dense(pedestal, scene, [0.0]) >= -0.02
    dirs1 = np.array([o.velocity for o in world.snapshot().obstacles])
    moving = nominal > 0
    assert np.any(np.abs(dirs1[moving] - dirs0[moving]) > 1e-3), "no obstacle ever bounced"


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_initial_placement(mode, seed):
    world = World(ARM, mode=mode, n_obstacles=8, seed=seed)
    phys = PlanarArm(ARM.lengths, link_radius=world.link_radius)
    scene = world.snapshot()
    centers = np.array([s.position for s in world.obstacle_states()])
    radii = []
    for o in scene.obstacles:  # bounding radii from the geometry itself
        if isinstance(o, Circle):
            radii.append(o.radius)
        else:
            radii.append(np.linalg.norm(o.vertices - centers[len(radii)], axis=1).max())
    radii = np.array(radii)
    d = np.linalg.norm(centers[:, None] - centers[None], axis=-1) + np.eye(len(radii)) * 1e9
    assert np.all(d >= radii[:, None] + radii[None])
    assert np.all(np.abs(centers) <= world.box - radii[:, None])
    assert np.all(np.linalg.norm(centers, axis=1) >= world.pedestal[1] + radii)
    # "waits" parks a disc on the goal pose or in the corridor on purpose: its start is clear.
    ends = (PARK_A,) if mode == "waits" else (PARK_A, GOAL_A)
    assert oracle.clearance_dense(phys, scene, np.stack(ends)).min() >= 0.9
    speeds = scene.speeds
    if mode == "static":
        assert np.all(speeds == 0)
    elif mode == "mixed":
        assert np.all(speeds[:4] == 0) and np.allclose(speeds[4:], 1.5)
    elif mode == "waits":  # the parked disc is still at first
        assert speeds[0] == 0 and np.allclose(speeds[1:], 1.5)
    else:
        assert np.allclose(speeds, 1.5)


def test_crossing_obstacles_are_aimed_at_the_swept_region():
    world = World(ARM, mode="crossing", n_obstacles=6, seed=4)
    s = np.linspace(0, 1, 60)[:, None]
    joints = oracle.forward_kinematics(ARM.lengths, PARK_A + s * (GOAL_A - PARK_A))
    u = np.linspace(0, 1, 40)[:, None, None]
    swept = joints[None, :, :-1] + u[..., None] * (joints[None, :, 1:] - joints[None, :, :-1])
    swept = swept.reshape(-1, 2)
    t = np.linspace(0, 3.05, 200)[:, None]
    for st in world.obstacle_states():
        track = st.position + t * st.velocity  # (T, 2)
        gap = np.linalg.norm(track[:, None] - swept[None], axis=-1).min()
        assert gap < st.radius, f"obstacle {st.index} never crosses the arm's path"


def test_static_geometry_accessors():
    world = World(ARM, n_obstacles=0, box=20.0, pedestal_radius=1.5)
    walls = world.walls
    assert walls.shape == (4, 2, 2)
    assert np.all(np.abs(walls) == 20.0)
    np.testing.assert_array_equal(walls[:, 1], np.roll(walls[:, 0], -1, axis=0))
    c, r = world.pedestal
    np.testing.assert_array_equal(c, [0, 0])
    assert r == 1.5
    assert len(world.snapshot()) == 0


def test_input_errors():
    with pytest.raises(UnknownOptionError, match="moving"):
        World(ARM, mode="swirling")
    with pytest.raises(InputError, match="place"):
        World(ARM, n_obstacles=2000)
    with pytest.raises(InputError, match="reach"):
        World(ARM, box=15.0)
    with pytest.raises(InputError, match="speed"):
        World(ARM, mode="crossing", speed=0.0)
    with pytest.raises(InputError, match="polygons"):
        World(ARM, polygons=1.5)
    world = World(ARM, n_obstacles=1)
    with pytest.raises(InputError, match="shape"):
        world.step([0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="dt"):
        world.step(PARK_A, dt=0.0)
    with pytest.raises(InputError, match="inside the box"):
        World(ARM, obstacles=[Circle((30, 0), 1.0)])


def test_each_link_segment_has_its_own_radius():
    world = World(THIN, mode="static", n_obstacles=0, q0=STRAIGHT, goal=STRAIGHT)
    links = [s for s in world.space.shapes if s.collision_type == LINK]
    # Each pymunk segment runs from its body's origin to (length, 0): the length names the link.
    assert {float(s.b.x): s.radius for s in links} == {7.0: 0.3, 6.0: 0.1, 4.0: 0.05}
    np.testing.assert_array_equal(world.link_radii, THIN.link_radii)
    assert world.link_radius == 0.3  # the thickest, for code that treats the links alike
    # min_link_radius raises each thinner link on its own.
    arm = PlanarArm((7.0, 6.0, 4.0), link_radius=(0.3, 0.0, 0.05))
    thick = World(
        arm, mode="static", n_obstacles=0, q0=STRAIGHT, goal=STRAIGHT, min_link_radius=0.1
    )
    links = [s for s in thick.space.shapes if s.collision_type == LINK]
    assert {float(s.b.x): s.radius for s in links} == {7.0: 0.3, 6.0: 0.1, 4.0: 0.1}


@pytest.mark.parametrize(
    "link, offset, touches",
    [(2, 0.2, False), (2, 0.02, True), (0, 0.2, True)],
)
def test_contacts_use_each_link_s_own_radius(link, offset, touches):
    """A unit disc whose surface is ``offset`` from link ``link``'s centreline (beside its
    midpoint) touches the link iff ``offset`` < that link's radius: 0.2 clears link 2 (radius
    0.05) though it is within the thickest link's 0.3, and is within link 0's 0.3."""
    start = np.concatenate(([0.0], np.cumsum(THIN.lengths)[:-1]))
    x = start[link] + 0.5 * THIN.lengths[link]
    disc = Circle((x, 1.0 + offset), 1.0)
    world = World(THIN, mode="static", obstacles=[disc], q0=STRAIGHT, goal=STRAIGHT)
    for _ in range(5):
        world.step(STRAIGHT)
    assert bool(world.contacts) == touches
    assert all(c.link == link and c.obstacle == 0 for c in world.contacts)
    if touches:  # the depth is the overlap of the disc with that link's own capsule
        assert world.contacts[0].depth == pytest.approx(THIN.link_radii[link] - offset, abs=2e-3)
