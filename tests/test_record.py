"""Tests of sim.record: a short recording read back from the .rrd (entities, timelines, values,
decimation, event levels), robustness to a missing strip or forces, the sinks chosen from the
command line and a complete file after Ctrl-C."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from bezier.paper import ARM, GOAL, PARK
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon
from sim import schema
from sim.record import Recorder
from sim.sinks import add_recording_args, open_sinks
from sim.world import World
from tests import oracle

PARK_A, GOAL_A = np.array(PARK), np.array(GOAL)


@dataclass
class FakeEvent:
    kind: str
    message: str
    time: float
    reason: str | None = None
    seconds: float | None = None


class FakeStrip:
    """The two things the recorder reads from a strip."""

    def __init__(self, configs: np.ndarray, forces: bool = True) -> None:
        self.configs = configs
        self._forces = forces

    def workspace_forces(self):
        if not self._forces:  # no node within the influence distance: no arrows
            return np.zeros((0, 2)), np.zeros((0, 2))
        a, _ = ARM.segments(self.configs[:1])
        return a[0], np.ones_like(a[0])


def make_world() -> World:
    # One obstacle on the path (the arm will touch it), one polygon and one mover off the path.
    mid = ARM.fk(0.5 * (PARK_A + GOAL_A))
    on_path = Circle(0.5 * (mid[1] + mid[2]), 1.0)
    square = Polygon([[12, -14], [14, -14], [14, -12], [12, -12]])
    return World(ARM, obstacles=[on_path, square, Circle((-12, -12), 1.0, velocity=(1.0, 0.5))])


def stream(name: str, path: Path) -> rr.RecordingStream:
    rec = rr.RecordingStream(f"test_{name}", recording_id=name)
    rec.save(path)
    return rec


def run(recorder: Recorder, world: World, n_ticks: int, strip_every: int = 1, **strip_kw):
    events_at = {
        5: [FakeEvent("plan", "initial plan", 0.05, seconds=0.002)],
        40: [FakeEvent("strip_broken", "strip broken", 0.4, reason="gap could not be closed")],
        41: [FakeEvent("fallback_planned", "fallback planned", 0.41, seconds=0.0123)],
        80: [FakeEvent("goal_reached", "goal reached", 0.8)],
    }
    qs = []
    for k in range(n_ticks):
        q = PARK_A + min(1.0, (k + 1) / 80) * (GOAL_A - PARK_A)
        world.step(q)
        qs.append(q)
        strip = None
        if strip_every and k % strip_every == 0:
            strip = FakeStrip(np.linspace(q, GOAL_A, 12), **strip_kw)
        recorder.log_tick(
            k,
            world.time,
            q,
            strip=strip,
            events=events_at.get(k, ()),
            metrics={"min_clearance": float(world.snapshot().clearance(ARM, q)), "tick_ms": 0.5},
        )
    return np.array(qs)


def read(path: Path) -> dict[str, list[dict]]:
    """Every row of every chunk, by entity path: {component or timeline: value}."""
    out: dict[str, list[dict]] = {}
    for chunk in RrdReader(path).store().stream().to_chunks():
        rb = chunk.to_record_batch()
        d = {}
        for name in rb.schema.names:
            col = rb.column(name)
            if name == "sim_time":
                d[name] = [v / 1e9 for v in col.cast("int64").to_pylist()]
            elif name not in ("rerun.controls.RowId", "log_time", "log_tick"):
                d[name] = col.to_pylist()
        n = chunk.num_rows
        rows = [{k: v[i] for k, v in d.items()} for i in range(n)]
        for r in rows:
            r["static"] = chunk.is_static
        out.setdefault(chunk.entity_path, []).extend(rows)
    for rows in out.values():
        rows.sort(key=lambda r: r.get("tick", -1))
    return out


def test_recording_has_entities_timelines_and_values(tmp_path):
    path = tmp_path / "run.rrd"
    world = make_world()
    recorder = Recorder(stream("full", path), ARM, world, geometry_hz=25.0)
    qs = run(recorder, world, 120)
    recorder.close()
    recorder.close()  # idempotent
    assert world.contacts, "the run must include a contact"

    schema = RrdReader(path).store().schema()
    assert {"tick", "sim_time"} <= {c.name for c in schema.index_columns()}
    entities = {c.entity_path for c in schema.component_columns()}
    expected = {
        "/world",
        "/world/walls",
        "/world/pedestal",
        "/world/arm/links",
        "/world/arm/joints",
        "/world/strip/configs",
        "/world/strip/path",
        "/world/forces",
        "/world/contacts",
        "/metrics/min_clearance",
        "/metrics/tick_ms",
        "/metrics/strip_nodes",
        "/metrics/fallbacks",
        "/events",
    }
    expected |= {f"/world/obstacles/{i}{s}" for i in range(3) for s in ("", "/shape", "/velocity")}
    assert expected <= entities

    data = read(path)
    # Geometry decimated to 25 Hz of simulated time (120 ticks of 10 ms = 1.2 s -> 30 frames).
    links = [r for r in data["/world/arm/links"] if not r["static"]]
    assert len(links) == 30
    assert np.all(np.diff([r["tick"] for r in links]) >= 3)
    for r in links:  # the logged arm is the arm's forward kinematics at that tick (float32)
        joints = oracle.forward_kinematics(ARM.lengths, qs[r["tick"]])
        segments = np.stack((joints[:-1], joints[1:]), axis=1)  # one strip per link
        np.testing.assert_allclose(np.array(r["LineStrips2D:strips"]), segments, atol=1e-4)
    moves = [r for r in data["/world/obstacles/2"] if "Transform3D:translation" in r]
    assert len(moves) == 30 and not np.allclose(
        moves[0]["Transform3D:translation"], moves[-1]["Transform3D:translation"]
    )
    # Scalars: every tick, batched.
    clear = data["/metrics/min_clearance"]
    ticks = [r["tick"] for r in clear if not r["static"]]
    assert ticks == list(range(120))
    nodes = [r["Scalars:scalars"] for r in data["/metrics/strip_nodes"] if not r["static"]]
    assert nodes == [[12.0]] * 120
    fallbacks = [r["Scalars:scalars"][0] for r in data["/metrics/fallbacks"] if not r["static"]]
    assert fallbacks[40] == 0.0 and fallbacks[41] == 1.0 and fallbacks[-1] == 1.0
    # Events with levels and details; contacts as WARN or ERROR.
    logs = [(r["TextLog:text"][0], r["TextLog:level"][0]) for r in data["/events"]]
    by_kind = {text.split("]")[0][1:]: (text, level) for text, level in logs}
    assert (
        by_kind["strip_broken"][1] == "WARN"
        and "gap could not be closed" in by_kind["strip_broken"][0]
    )
    assert "12.3 ms" in by_kind["fallback_planned"][0]
    assert by_kind["goal_reached"][1] == "INFO"
    assert by_kind["contact"][1] in ("WARN", "ERROR")
    assert "obstacle 0" in by_kind["contact"][0]
    # Contact bursts (a link pushing an obstacle) are rate-limited but every touch is counted.
    contact_msgs = [text for text, _ in logs if text.startswith("[contact]")]
    touches = [
        int(m.split(" touches")[0].rsplit(", ", 1)[1]) if "touches" in m else 1
        for m in contact_msgs
    ]
    assert sum(touches) == len(world.contacts)
    assert len(contact_msgs) < len(world.contacts) or len(world.contacts) == 1
    points = [r for r in data["/world/contacts"] if not r["static"]]
    assert sum(len(r["Points2D:positions"]) for r in points) == len(world.contacts)
    # The y-flip on the world root.
    (flip,) = [r for r in data["/world"] if r["static"]]
    np.testing.assert_allclose(np.ravel(flip["Transform3D:scale"]), [1, -1, 1])


@pytest.mark.parametrize("strip_every, forces", [(0, True), (3, False)])
def test_missing_strip_or_forces(tmp_path, strip_every, forces):
    path = tmp_path / "partial.rrd"
    world = make_world()
    with Recorder(stream(f"partial{strip_every}", path), ARM, world) as recorder:
        run(recorder, world, 30, strip_every=strip_every, forces=forces)
    data = read(path)
    configs = [r for r in data["/world/strip/configs"] if not r["static"]]
    assert configs
    counts = [len(r["LineStrips2D:strips"]) for r in configs]
    if strip_every == 0:
        assert set(counts) == {0}
    else:
        assert set(counts) <= {0, 12} and 12 in counts
    forces_rows = [r for r in data["/world/forces"] if not r["static"]]
    assert all(len(r["Arrows2D:vectors"]) == 0 for r in forces_rows)


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_recording_args(parser, "logs/demo.rrd")
    return parser.parse_args(argv)


def test_open_sinks_default_saves_to_the_default_file(tmp_path):
    sinks = open_sinks(parse([]), ARM, name="demo", default_save=tmp_path / "demo.rrd")
    recorder = sinks.recorder
    recorder.attach(make_world())
    assert recorder.enabled and sinks.path == tmp_path / "demo.rrd" and sinks.viewer is None
    recorder.log_tick(0, 0.0, PARK_A)
    sinks.close()
    entities = {c.entity_path for c in RrdReader(sinks.path).store().schema().component_columns()}
    assert "/world/arm/links" in entities


def test_open_sinks_save_and_no_record(tmp_path):
    target = tmp_path / "sub" / "x.rrd"
    sinks = open_sinks(parse(["--save", str(target)]), ARM, name="x", default_save="unused.rrd")
    sinks.recorder.log_tick(0, 0.0, PARK_A)
    sinks.close()
    assert target.exists()
    off = open_sinks(parse(["--no-record"]), ARM, name="n", default_save=tmp_path / "n" / "n.rrd")
    assert not off.recorder.enabled and off.path is None
    off.recorder.log_tick(0, 0.0, PARK_A, strip=None, events=[FakeEvent("plan", "p", 0.0)])
    off.recorder.flush()
    off.close()
    assert not (tmp_path / "n").exists()
    with pytest.raises(SystemExit):
        parse(["--spawn", "--serve"])  # one viewer at a time
    assert parse(["--connect"]).connect == ""
    assert parse(["--connect", "rerun+http://127.0.0.1:1/proxy"]).connect.endswith("/proxy")


def test_ctrl_c_leaves_a_complete_file(tmp_path):
    path = tmp_path / "interrupted.rrd"
    world = make_world()
    with pytest.raises(KeyboardInterrupt), Recorder(stream("ctrlc", path), ARM, world) as rec:
        for k in range(37):  # stops mid-batch: buffered columns must still reach the file
            world.step(PARK_A)
            rec.log_tick(k, world.time, PARK_A, metrics={"tick_ms": 1.0})
        raise KeyboardInterrupt
    data = read(path)
    assert [r["tick"] for r in data["/metrics/tick_ms"] if not r["static"]] == list(range(37))
    assert max(r["tick"] for r in data["/world/arm/links"] if not r["static"]) >= 33


def test_event_levels_waiting_for_an_occupied_goal_is_calm():
    """goal_occupied (emitted once by the Replanner while an obstacle sits on the goal) is INFO,
    not the ERROR of a failed fallback; contacts are WARN up to a graze, ERROR deeper."""
    assert schema.event_level("goal_occupied") == "INFO"
    assert schema.event_level("fallback_failed") == "ERROR"
    assert schema.event_level("strip_broken") == "WARN"
    assert schema.event_level("some_new_kind") == "INFO"
    assert schema.contact_level(schema.CONTACT_GRAZE) == "WARN"
    assert schema.contact_level(2 * schema.CONTACT_GRAZE) == "ERROR"
    assert schema.event_kind(schema.event_text("goal_occupied", "goal occupied, waiting")) == (
        "goal_occupied"
    )


def test_each_obstacle_s_predicted_path_is_drawn(tmp_path):
    """``world/obstacles/<i>/predicted``: the snapshot's prediction in the obstacle's frame, along
    a path, at constant velocity, nothing for an obstacle at rest."""
    path = tmp_path / "predicted.rrd"
    scripted = Circle((-12.0, 10.0), 1.0, path=([1.0, 2.0], [(-10.0, 10.0), (-10.0, 12.0)]))
    square = Polygon([[12, -14], [14, -14], [14, -12], [12, -12]])
    world = World(ARM, obstacles=[scripted, Circle((-12, -12), 1.0, velocity=(1.0, 0.5)), square])
    scenes = {}
    with Recorder(stream("predicted", path), ARM, world, geometry_hz=25.0) as recorder:
        for k in range(60):
            world.step(PARK_A)
            scenes[k] = world.snapshot()
            recorder.log_tick(k, world.time, PARK_A)
    data = read(path)
    times = np.linspace(0.0, schema.PREDICTION_HORIZON, schema.PREDICTION_SAMPLES)
    for i in range(3):
        rows = [r for r in data[f"/{schema.prediction_path(i)}"] if not r["static"]]
        assert len(rows) == 15  # 0.6 s at 25 Hz
        for r in rows:
            strips = r["LineStrips2D:strips"]
            o = scenes[r["tick"]].obstacles[i]
            if i == 2:
                assert not strips  # at rest: nothing drawn
                continue
            want = [o.moved(t).center - o.center for t in times]
            np.testing.assert_allclose(np.array(strips[0]), want, atol=1e-4)
    # Known answer, first frame (t = 0.01 s): at 0.01 + 3 s the scripted disc is 1.01 s past its
    # last knot (-10, 12) at 2 units/s upward, seen from (-11.98, 10).
    first = next(r for r in data[f"/{schema.prediction_path(0)}"] if not r["static"])
    np.testing.assert_allclose(first["LineStrips2D:strips"][0][-1], (1.98, 4.02), atol=1e-4)


def test_each_link_is_drawn_at_its_own_radius(tmp_path):
    """``world/arm/links``: one strip per link (its two joints) and the world's radius of each
    link as the strips' static radii, not the thickest link's for all."""
    arm = PlanarArm((7.0, 6.0, 4.0), link_radius=(0.3, 0.1, 0.05))
    q = np.array([0.3, -0.5, 0.8])
    world = World(arm, mode="static", n_obstacles=0, q0=q, goal=q)
    path = tmp_path / "radii.rrd"
    with Recorder(stream("radii", path), arm, world) as recorder:
        world.step(q)
        recorder.log_tick(0, world.time, q)
    rows = read(path)["/world/arm/links"]
    (style,) = [r for r in rows if r["static"]]
    np.testing.assert_allclose(style["LineStrips2D:radii"], [0.3, 0.1, 0.05], rtol=1e-6)
    (frame,) = [r for r in rows if not r["static"]]
    joints = oracle.forward_kinematics(arm.lengths, q)
    want = np.stack((joints[:-1], joints[1:]), axis=1)  # (3, 2, 2)
    np.testing.assert_allclose(np.array(frame["LineStrips2D:strips"]), want, atol=1e-4)
