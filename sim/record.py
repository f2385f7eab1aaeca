"""The Rerun recorder: what the world, the arm and the controller did, on timelines ``tick`` and
``sim_time``, under the entity paths of :mod:`sim.schema`.

Cost control (a control tick must not wait on logging): geometry is sampled at ``geometry_hz``
of simulated time (default 30 Hz) and, like the scalars, buffered as columns
(:class:`sim.columns.Columns`) and sent with ``send_columns`` in batches; at most
``sends_per_tick`` batches go out per :meth:`Recorder.log_tick`, so no tick pays for a whole
batch. Only rare things (events, contacts) are logged directly; contact messages are rate-limited
per link/obstacle pair (:data:`CONTACT_LOG_INTERVAL`), every touch counted.

The recorder reads the arm, ``q``, the :class:`~sim.world.World` (static geometry, obstacle
states, contacts), the controller's strip (:class:`~sim.controller.StripView`, or None) and
events (:class:`~sim.controller.EventRecord`). Which sinks it writes to (a file, a viewer) is
chosen by :mod:`sim.sinks`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr
from numpy.typing import ArrayLike, NDArray

from elastic._validate import positive
from elastic.arm import PlanarArm
from elastic.errors import InputError
from elastic.scene import Scene
from sim import schema
from sim.columns import Columns
from sim.controller import EventRecord, StripView

if TYPE_CHECKING:
    from sim.world import Contact, World

CONTACT_LOG_INTERVAL = 0.25  # s of sim time between two contact messages of one link/obstacle


def predicted_paths(scene: Scene) -> list[NDArray]:
    """Each obstacle's predicted displacement from where it is now, ``(P, 2)`` at
    :data:`~sim.schema.PREDICTION_SAMPLES` times over :data:`~sim.schema.PREDICTION_HORIZON`
    (``Scene.predict``'s motion: along a path, else at constant velocity), or ``(0, 2)`` (nothing
    drawn) for an obstacle at rest. One call per obstacle family (the packed path tables)."""
    pk = scene.packed
    times = np.linspace(0.0, schema.PREDICTION_HORIZON, schema.PREDICTION_SAMPLES)[:, None]
    shift = np.zeros((len(times), pk.size, 2))
    if pk.circle_index.size:
        shift[:, pk.circle_index] = pk.circle_shift(times)
    if pk.polygon_index.size:
        shift[:, pk.polygon_index] = pk.polygon_shift(times)
    still = np.zeros((0, 2))
    return [shift[:, i] if scene.speeds[i] > 0 else still for i in range(pk.size)]


def _positive_int(v: int, name: str) -> int:
    if int(v) != v or v < 1:
        raise InputError(f"{name} must be a positive integer, got {v!r}")
    return int(v)


class Recorder:
    """Logs a run to a ``rr.RecordingStream`` (or does nothing when ``rec`` is None).

    Args:
        rec: the stream (its sinks already set); ``None`` disables recording.
        arm: the arm being recorded.
        world: the world; its static geometry is logged now (or at :meth:`attach`).
        geometry_hz: geometry samples per second of simulated time.
        batch_frames: geometry samples per ``send_columns`` batch.
        scalar_batch: ticks of scalars per batch.
        sends_per_tick: batches sent per :meth:`log_tick` at most (more when the queue is long).
        force_scale: drawn arrow length per unit of strip force.
        max_strip_arms: at most this many strip configurations drawn as faint arms (evenly
            spaced); the end-effector path uses all of them.
    """

    def __init__(
        self,
        rec: rr.RecordingStream | None,
        arm: PlanarArm,
        world: World | None = None,
        *,
        geometry_hz: float = 30.0,
        batch_frames: int = 15,
        scalar_batch: int = 100,
        sends_per_tick: int = 1,
        force_scale: float = 1.0,
        max_strip_arms: int = 24,
    ) -> None:
        self.rec = rec
        self.arm = arm
        self.world: World | None = None
        self._period = 1.0 / positive(geometry_hz, "geometry_hz")
        self._batch_frames = _positive_int(batch_frames, "batch_frames")
        self._scalar_batch = _positive_int(scalar_batch, "scalar_batch")
        self._sends_per_tick = max(1, int(sends_per_tick))
        self._force_scale = float(force_scale)
        self._max_strip_arms = max(2, int(max_strip_arms))
        self._next_geometry = -math.inf
        self._frames = 0
        self._scalar_rows = 0
        self._geometry: dict[str, Columns] = {}
        self._scalars: dict[str, Columns] = {}
        self._pending: deque[Columns] = deque()
        self._max_pending = 64  # grows to 4 batches' worth of columns
        self._fallbacks = 0
        self._contacts_seen = 0
        self._contact_backlog: dict[tuple[int, int], list[Contact]] = {}
        self._contact_logged: dict[tuple[int, int], float] = {}
        self._contact_points: list[NDArray] = []
        self._time_set = -1  # the tick rec.set_time was last called for
        self._last_tick = (0, 0.0)
        self._closed = False
        if world is not None:
            self.attach(world)

    @property
    def enabled(self) -> bool:
        """False for a ``--no-record`` recorder (every method is a no-op)."""
        return self.rec is not None and not self._closed

    def _stream(self) -> rr.RecordingStream:
        assert self.rec is not None
        return self.rec

    # ------------------------------------------------------------------------------ static
    def attach(self, world: World) -> None:
        """Record ``world`` from now on; its static geometry is logged once."""
        self.world = world
        if self.enabled:
            self._log_box(world)
            self._log_obstacle_shapes(world)
            self._log_styles()

    def _log_box(self, world: World) -> None:
        """The y-flip on the world root, the walls and the pedestal."""
        rec = self._stream()
        rec.log(schema.WORLD, rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
        walls = np.asarray(world.walls, dtype=float)
        outline = np.vstack((walls[:, 0], walls[:1, 0]))
        rec.log(schema.WALLS, rr.LineStrips2D([outline], colors=schema.WALL_COLOR), static=True)
        center, radius = world.pedestal
        if radius > 0:
            disc = rr.Points2D([center], radii=[radius], colors=schema.PEDESTAL_COLOR)
            rec.log(schema.PEDESTAL, disc, static=True)

    def _log_obstacle_shapes(self, world: World) -> None:
        """Each obstacle's shape in its own frame, and the style of its velocity arrow."""
        rec = self._stream()
        speeds = np.asarray(world.nominal_speeds, dtype=float)
        for s in world.obstacle_states():
            color = schema.MOVING_COLOR if speeds[s.index] > 0 else schema.STATIC_COLOR
            path = schema.obstacle_path(s.index)
            if s.vertices is None:
                shape: Any = rr.Points2D([[0.0, 0.0]], radii=[s.radius], colors=color)
            else:
                local = np.asarray(s.vertices) - np.asarray(s.position)
                shape = rr.LineStrips2D([np.vstack((local, local[:1]))], colors=color, radii=0.08)
            rec.log(f"{path}/shape", shape, static=True)
            arrow = rr.Arrows2D.from_fields(origins=[[0.0, 0.0]], colors=color, radii=0.06)
            rec.log(f"{path}/velocity", arrow, static=True)
            style = rr.LineStrips2D.from_fields(colors=schema.PREDICTION_COLOR, radii=0.05)
            rec.log(schema.prediction_path(s.index), style, static=True)

    def _log_styles(self) -> None:
        """Colours and radii of the per-tick geometry, and the names of the metrics' series."""
        rec = self._stream()
        assert self.world is not None
        link_r = np.asarray(self.world.link_radii, dtype=float)  # (n,): one strip per link
        styles = (
            (schema.ARM_LINKS, rr.LineStrips2D.from_fields(radii=link_r, colors=schema.ARM_COLOR)),
            (schema.ARM_JOINTS, rr.Points2D.from_fields(radii=0.3, colors=schema.JOINT_COLOR)),
            (
                schema.STRIP_CONFIGS,
                rr.LineStrips2D.from_fields(radii=0.05, colors=schema.STRIP_COLOR),
            ),
            (schema.STRIP_PATH, rr.LineStrips2D.from_fields(radii=0.08, colors=schema.PATH_COLOR)),
            (schema.FORCES, rr.Arrows2D.from_fields(radii=0.05, colors=schema.FORCE_COLOR)),
            (schema.CONTACTS, rr.Points2D.from_fields(radii=0.25, colors=schema.CONTACT_COLOR)),
        )
        for path, arch in styles:
            rec.log(path, arch, static=True)
        for name in schema.STANDARD_METRICS:
            rec.log(schema.metric_path(name), rr.SeriesLines(names=name), static=True)

    # ------------------------------------------------------------------------------ per tick
    def log_tick(
        self,
        tick: int,
        sim_time: float,
        q: ArrayLike,
        *,
        strip: StripView | None = None,
        events: Iterable[EventRecord] = (),
        metrics: Mapping[str, float] | None = None,
    ) -> None:
        """Record one control tick.

        Args:
            tick: the tick index (timeline ``tick``).
            sim_time: simulated time (s, timeline ``sim_time``).
            q: ``(n,)`` the arm's configuration.
            strip: the controller's strip, or None.
            events: this tick's events.
            metrics: scalars to plot under ``metrics/<name>``, e.g. ``min_clearance``,
                ``tick_ms``; non-finite values are skipped. ``strip_nodes`` and the cumulative
                ``fallbacks`` are added from ``strip`` and ``events`` unless given.
        """
        if not self.enabled:
            return
        tick, sim_time = int(tick), float(sim_time)
        self._last_tick = (tick, sim_time)
        events = tuple(events)
        self._fallbacks += sum(1 for e in events if e.kind.startswith("fallback"))
        if events:
            self._log_events(tick, sim_time, events)
        new_contacts = self._new_contacts()
        if new_contacts or self._contact_backlog:
            self._log_contacts(tick, sim_time, new_contacts)
        values = dict(metrics or {})
        values.setdefault("strip_nodes", 0 if strip is None else len(strip.configs))
        values.setdefault("fallbacks", self._fallbacks)
        self._add_scalars(tick, sim_time, values)
        if sim_time >= self._next_geometry:
            self._geometry_frame(tick, sim_time, np.asarray(q, dtype=float), strip)
            nxt = self._next_geometry + self._period  # keep the grid unless we fell behind it
            self._next_geometry = nxt if sim_time < nxt else sim_time + self._period
            self._log_contact_points(tick, sim_time)
            self._drain(0)  # a geometry tick sends nothing (unless the queue overflows)
        else:
            self._drain(self._sends_per_tick)

    def _add_scalars(self, tick: int, t: float, values: Mapping[str, float]) -> None:
        for name, v in values.items():
            v = float(v)
            if math.isfinite(v):
                self._column(self._scalars, schema.metric_path(name), "scalar").add(tick, t, v)
        self._scalar_rows += 1
        if self._scalar_rows >= self._scalar_batch:
            self._queue(self._scalars)
            self._scalar_rows = 0

    def _column(self, table: dict[str, Columns], entity: str, kind: str) -> Columns:
        col = table.get(entity)
        if col is None:
            col = table[entity] = Columns(entity, kind)
        return col

    def _queue(self, table: dict[str, Columns], same_times: bool = False) -> None:
        cols = [c for c in table.values() if c.rows]
        if same_times and cols:  # geometry: every entity got one row per frame
            shared = cols[0].time_columns()
            expanded = []
            for c in cols:
                c.indexes = shared
                if c.kind == "obstacles":  # one frame row of all obstacles -> per-obstacle
                    expanded.extend(self._split_obstacles(c))
                else:
                    expanded.append(c)
            cols = expanded
        self._pending.extend(cols)
        self._max_pending = max(self._max_pending, 4 * len(cols))
        table.clear()

    @staticmethod
    def _split_obstacles(c: Columns) -> list[Columns]:
        pos = np.stack([r[0] for r in c.rows])  # (K, M, 2)
        vel = np.stack([r[1] for r in c.rows])
        out = []
        for i in range(pos.shape[1]):
            path = schema.obstacle_path(i)
            predicted = [r[2][i] for r in c.rows]  # (P, 2) or (0, 2) each
            for entity, kind, data in (
                (path, "translation", pos[:, i]),
                (f"{path}/velocity", "vector", vel[:, i]),
                (schema.prediction_path(i), "strip", predicted),
            ):
                col = Columns(entity, kind)
                col.rows, col.ticks, col.times = list(data), c.ticks, c.times
                col.indexes = c.indexes
                out.append(col)
        return out

    def _drain(self, budget: int) -> None:
        """Send ``budget`` queued batches, more if the queue is longer than a few batches."""
        rec = self._stream()
        budget = max(budget, len(self._pending) - self._max_pending)
        for _ in range(min(budget, len(self._pending))):
            self._pending.popleft().send(rec)

    def _geometry_frame(self, tick: int, t: float, q: NDArray, strip: StripView | None) -> None:
        g = self._geometry
        c = np.zeros((0, self.arm.n)) if strip is None else np.asarray(strip.configs, dtype=float)
        everything = self.arm.fk(np.vstack((q, c)))  # one fk call: the arm, then the strip
        joints, strip_arms = everything[0], everything[1:]
        links = np.stack((joints[:-1], joints[1:]), axis=1)  # (n, 2, 2): link i's two joints
        self._column(g, schema.ARM_LINKS, "strips").add(tick, t, links)
        self._column(g, schema.ARM_JOINTS, "points").add(tick, t, joints)
        if self.world is not None:
            pos, vel = self.world.obstacle_arrays()  # positions (M, 2), velocities (M, 2)
            predicted = predicted_paths(self.world.snapshot())
            self._column(g, schema.OBSTACLES, "obstacles").add(tick, t, (pos, vel, predicted))
        path_xy, arms = strip_arms[:, -1], strip_arms  # (N, 2), (N, n+1, 2)
        if len(arms) > self._max_strip_arms:  # evenly spaced faint arms, both ends kept
            arms = arms[np.linspace(0, len(arms) - 1, self._max_strip_arms).round().astype(int)]
        self._column(g, schema.STRIP_CONFIGS, "strips").add(tick, t, arms)
        self._column(g, schema.STRIP_PATH, "strip").add(tick, t, path_xy)
        if strip is None:
            origins, vectors = np.zeros((0, 2)), np.zeros((0, 2))
        else:
            points, forces = strip.workspace_forces()
            origins = np.asarray(points, dtype=float).reshape(-1, 2)
            vectors = self._force_scale * np.asarray(forces, dtype=float).reshape(-1, 2)
        self._column(g, schema.FORCES, "arrows").add(tick, t, (origins, vectors))
        self._frames += 1
        if self._frames >= self._batch_frames:
            self._queue(g, same_times=True)
            self._frames = 0

    def _new_contacts(self) -> list[Contact]:
        contacts = [] if self.world is None else self.world.contacts
        if len(contacts) <= self._contacts_seen:
            return []
        new = list(contacts[self._contacts_seen :])
        self._contacts_seen = len(contacts)
        return new

    def _set_time(self, tick: int, t: float) -> None:
        if self._time_set != tick:
            rec = self._stream()
            rec.set_time(schema.TICK, sequence=tick)
            rec.set_time(schema.SIM_TIME, duration=t)
            self._time_set = tick

    def _log_events(self, tick: int, t: float, events: tuple[EventRecord, ...]) -> None:
        self._set_time(tick, t)
        for e in events:
            self._event_line(e)

    def log_event(self, event: EventRecord) -> None:
        """Record an event outside :meth:`log_tick` (e.g. the run was interrupted), at the time
        of the last tick logged."""
        if self.enabled:
            self._set_time(*self._last_tick)
            self._event_line(event)

    def _event_line(self, e: EventRecord) -> None:
        """One ``events`` line: ``[kind] message (reason: ...) [x ms]``."""
        text = schema.event_text(e.kind, e.message)
        if e.reason and e.reason not in text:
            text += f" (reason: {e.reason})"
        if e.seconds is not None and f"{1e3 * float(e.seconds):.1f} ms" not in text:
            text += f" [{1e3 * float(e.seconds):.1f} ms]"
        self._stream().log(schema.EVENTS, rr.TextLog(text, level=schema.event_level(e.kind)))

    def _log_contacts(self, tick: int, t: float, contacts: list[Contact]) -> None:
        """One message per (link, obstacle) pair at most every ``CONTACT_LOG_INTERVAL`` s.

        A link pushing an obstacle touches it again and again (begin, separate, begin...): the
        touches in between are counted and reported with the next message or at :meth:`flush`.
        """
        self._contact_points.extend(c.point for c in contacts)
        for c in contacts:
            self._contact_backlog.setdefault((c.link, c.obstacle), []).append(c)
        for pair in list(self._contact_backlog):
            last = self._contact_logged.get(pair, -math.inf)
            if t - last >= CONTACT_LOG_INTERVAL:
                self._report_contacts(tick, t, pair, self._contact_backlog.pop(pair))
                self._contact_logged[pair] = t

    def _report_contacts(
        self, tick: int, t: float, pair: tuple[int, int], cs: list[Contact]
    ) -> None:
        self._set_time(tick, t)
        depth = max(float(c.depth) for c in cs)
        p = cs[0].point
        more = f", {len(cs)} touches until t = {cs[-1].time:.3f} s" if len(cs) > 1 else ""
        message = (
            f"link {pair[0]} touched obstacle {pair[1]} at ({p[0]:.2f}, {p[1]:.2f}), "
            f"t = {cs[0].time:.3f} s, depth {depth:.3f}{more}"
        )
        text = schema.event_text("contact", message)
        self._stream().log(schema.EVENTS, rr.TextLog(text, level=schema.contact_level(depth)))

    def _log_contact_points(self, tick: int, t: float) -> None:
        if self._contact_points:
            self._set_time(tick, t)
            self._stream().log(schema.CONTACTS, rr.Points2D(np.array(self._contact_points)))
            self._contact_points = []

    # ------------------------------------------------------------------------------ sinks
    def flush(self) -> None:
        """Send every buffered column and wait until the sinks have it."""
        if not self.enabled:
            return
        tick, t = self._last_tick
        for pair in list(self._contact_backlog):
            self._report_contacts(tick, t, pair, self._contact_backlog.pop(pair))
        self._log_contact_points(tick, t)
        self._queue(self._geometry, same_times=True)
        self._queue(self._scalars)
        self._frames = self._scalar_rows = 0
        self._drain(len(self._pending))
        self._stream().flush()

    def close(self) -> None:
        """Flush, then close the sinks (the .rrd file gets its footer). Idempotent."""
        if self.rec is None or self._closed:
            return
        try:
            self.flush()
        finally:
            self._closed = True
            self.rec.disconnect()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
