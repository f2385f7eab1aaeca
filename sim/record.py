"""The Rerun recorder: what the world, the arm and the replanner did, on timelines ``tick`` and
``sim_time``.

Entity paths (y up: ``world`` carries the static transform ``scale (1, -1, 1)`` because Rerun's 2D
views are y-down; the default blueprint's 2D view has its origin at ``/``, above it):

====================================  ==========================================================
``world/walls``, ``world/pedestal``   static: the box edges, the disc around the base
``world/arm/links``, ``.../joints``   the arm (LineStrips2D) and its joints (Points2D)
``world/obstacles/<i>``               Transform3D translation (obstacles only translate); static
                                      child ``shape`` (disc or outline), child ``velocity``
                                      (Arrows2D: one second of motion)
``world/strip/configs``, ``.../path`` the strip as faint arms; its end-effector path
``world/forces``                      Arrows2D: the strip's repulsive forces (``workspace_forces``)
``world/contacts``                    Points2D where a link touched an obstacle
``metrics/<name>``                    Scalars: ``min_clearance``, ``tick_ms``, ``strip_nodes``,
                                      ``fallbacks`` (cumulative) and any other metric given
``events``                            TextLog: replanner events and contacts, with levels
====================================  ==========================================================

Cost control (a control tick must not wait on logging): geometry is sampled at ``geometry_hz``
of simulated time (default 30 Hz) and, like the scalars, buffered as columns and sent with
``send_columns`` in batches; at most ``sends_per_tick`` batches go out per :meth:`log_tick`, so
no tick pays for a whole batch. Only rare things (events, contacts) are logged directly; contact
messages are rate-limited per link/obstacle pair (``CONTACT_LOG_INTERVAL``), every touch counted.
Everything is read from plain objects: the arm, ``q``, the world's ``obstacle_states()`` /
``contacts`` / static geometry, the strip's ``configs`` and ``workspace_forces()``, events with
``.kind``, ``.message`` (and optional ``.reason``, ``.seconds``). Strip and forces may be None.
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import time
from collections import deque
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any
from urllib.parse import quote

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from numpy.typing import ArrayLike, NDArray

from elastic._validate import positive
from elastic.arm import PlanarArm
from elastic.errors import InputError

DEFAULT_GRPC_PORT = 9876
DEFAULT_WEB_PORT = 9090
CONTACT_GRAZE = 0.02  # contacts shallower than this are WARN, deeper ones ERROR (length units)
CONTACT_LOG_INTERVAL = 0.25  # s of sim time between two contact messages of one link/obstacle

LEVELS: dict[str, Any] = {  # event kind -> rr.TextLogLevel
    "plan": rr.TextLogLevel.INFO,
    "strip_broken": rr.TextLogLevel.WARN,
    "fallback_planned": rr.TextLogLevel.INFO,
    "fallback_failed": rr.TextLogLevel.ERROR,
    "goal_reached": rr.TextLogLevel.INFO,
    "evade": rr.TextLogLevel.WARN,
    "hold": rr.TextLogLevel.WARN,
}

_ARM_COLOR = (60, 120, 230)
_JOINT_COLOR = (20, 40, 90)
_STRIP_COLOR = (90, 140, 220, 50)
_PATH_COLOR = (250, 170, 40)
_FORCE_COLOR = (230, 50, 50)
_CONTACT_COLOR = (220, 0, 200)
_MOVING_COLOR = (240, 130, 40)
_STATIC_COLOR = (140, 140, 140)
_WALL_COLOR = (60, 60, 60)
_PEDESTAL_COLOR = (90, 90, 90)


def default_blueprint() -> rrb.Blueprint:
    """The 2D world view beside the metrics' time series and the event log."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(name="world", origin="/", contents=["/world/**"]),
            rrb.Vertical(
                rrb.TimeSeriesView(name="min clearance", origin="/metrics/min_clearance"),
                rrb.TimeSeriesView(name="tick ms", origin="/metrics/tick_ms"),
                rrb.TimeSeriesView(
                    name="strip",
                    origin="/metrics",
                    contents=["/metrics/strip_nodes", "/metrics/fallbacks"],
                ),
                rrb.TextLogView(name="events", origin="/events"),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="sim_time"),
        collapse_panels=True,
    )


class _Columns:
    """Rows of one entity's data with their times, sent as one ``send_columns`` call."""

    __slots__ = ("entity", "indexes", "kind", "rows", "ticks", "times")

    def __init__(self, entity: str, kind: str) -> None:
        self.entity, self.kind = entity, kind
        self.rows: list[Any] = []
        self.ticks: list[int] = []
        self.times: list[float] = []
        self.indexes: list[rr.TimeColumn] | None = None  # shared by columns with equal times

    def add(self, tick: int, t: float, row: Any) -> None:
        self.ticks.append(tick)
        self.times.append(t)
        self.rows.append(row)

    def send(self, rec: rr.RecordingStream) -> None:
        if not self.rows:
            return
        rows, k = self.rows, self.kind
        if k == "scalar":
            cols = rr.Scalars.columns(scalars=np.asarray(rows, dtype=float))
        elif k == "translation":
            xy = np.asarray(rows, dtype=float)
            cols = rr.Transform3D.columns(translation=np.column_stack((xy, np.zeros(len(xy)))))
        elif k == "vector":
            cols = rr.Arrows2D.columns(vectors=np.asarray(rows, dtype=float))
        elif k == "points":
            cols = rr.Points2D.columns(positions=np.concatenate(rows).reshape(-1, 2)).partition(
                [len(r) for r in rows]
            )
        elif k == "strip":  # each row: one strip (P_i, 2), or an empty one (nothing drawn)
            keep: Any = [r for r in rows if len(r)]
            if keep and all(len(r) == len(keep[0]) for r in keep):
                keep = np.stack(keep)  # (K, P, 2): rerun's numpy fast path, no per-strip loop
            cols = rr.LineStrips2D.columns(strips=keep).partition([int(len(r) > 0) for r in rows])
        elif k == "strips":  # each row: (N_i, P, 2), N_i strips of P points
            flat: Any = np.concatenate(rows) if rows else np.zeros((0, 2, 2))
            cols = rr.LineStrips2D.columns(strips=flat).partition([len(r) for r in rows])
        elif k == "arrows":  # each row: (origins (K, 2), vectors (K, 2))
            o = np.concatenate([r[0] for r in rows]).reshape(-1, 2)
            v = np.concatenate([r[1] for r in rows]).reshape(-1, 2)
            cols = rr.Arrows2D.columns(origins=o, vectors=v).partition([len(r[0]) for r in rows])
        else:
            raise AssertionError(k)
        rec.send_columns(self.entity, indexes=self.indexes or self.time_columns(), columns=cols)

    def time_columns(self) -> list[rr.TimeColumn]:
        return [
            rr.TimeColumn("tick", sequence=np.asarray(self.ticks, dtype=np.int64)),
            rr.TimeColumn("sim_time", duration=np.asarray(self.times, dtype=float)),
        ]


def _circle(center: ArrayLike, radius: float, n: int = 64) -> NDArray:
    a = np.linspace(0, 2 * np.pi, n + 1)
    return np.asarray(center, dtype=float) + radius * np.stack((np.cos(a), np.sin(a)), axis=-1)


class Recorder:
    """Logs a run to a ``rr.RecordingStream`` (or does nothing when ``rec`` is None).

    Args:
        rec: the stream (its sinks already set); ``None`` disables recording.
        arm: the arm being recorded.
        world: a :class:`sim.world.World` (or anything with ``obstacle_states()``, ``walls``,
            ``pedestal``, ``nominal_speeds``, ``contacts``); its static geometry is logged now.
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
        world: Any = None,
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
        self.world = world
        self._period = 1.0 / positive(geometry_hz, "geometry_hz")
        for name, v in (("batch_frames", batch_frames), ("scalar_batch", scalar_batch)):
            if int(v) != v or v < 1:
                raise InputError(f"{name} must be a positive integer, got {v!r}")
        self._batch_frames, self._scalar_batch = int(batch_frames), int(scalar_batch)
        self._sends_per_tick = max(1, int(sends_per_tick))
        self._force_scale = float(force_scale)
        self._max_strip_arms = max(2, int(max_strip_arms))
        self._next_geometry = -math.inf
        self._frames = 0
        self._scalar_rows = 0
        self._geometry: dict[str, _Columns] = {}
        self._scalars: dict[str, _Columns] = {}
        self._pending: deque[_Columns] = deque()
        self._max_pending = 64  # grows to 4 batches' worth of columns
        self._fallbacks = 0
        self._contacts_seen = 0
        self._contact_backlog: dict[tuple[int, int], list[Any]] = {}
        self._contact_logged: dict[tuple[int, int], float] = {}
        self._contact_points: list[NDArray] = []
        self._time_set = -1  # the tick rec.set_time was last called for
        self._last_tick = (0, 0.0)
        self._closed = False
        self.path: Path | None = None  # the .rrd file, when saving
        self.web_url: str | None = None  # the web viewer's address, when serving
        self._server: subprocess.Popen[bytes] | None = None
        if rec is not None and world is not None:
            self.log_static(world)

    @property
    def enabled(self) -> bool:
        """False for a ``--no-record`` recorder (every method is a no-op)."""
        return self.rec is not None and not self._closed

    # ------------------------------------------------------------------------------ static
    def log_static(self, world: Any) -> None:
        """The y-flip, walls, pedestal and each obstacle's shape (all static)."""
        if not self.enabled:
            return
        rec = self.rec
        assert rec is not None
        rec.log("world", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
        walls = np.asarray(world.walls, dtype=float)
        rec.log(
            "world/walls",
            rr.LineStrips2D([np.vstack((walls[:, 0], walls[:1, 0]))], colors=_WALL_COLOR),
            static=True,
        )
        center, radius = world.pedestal
        if radius > 0:
            rec.log(
                "world/pedestal",
                rr.Points2D([center], radii=[radius], colors=_PEDESTAL_COLOR),
                static=True,
            )
        speeds = np.asarray(world.nominal_speeds, dtype=float)
        for s in world.obstacle_states():
            color = _MOVING_COLOR if speeds[s.index] > 0 else _STATIC_COLOR
            path = f"world/obstacles/{s.index}"
            if s.vertices is None:
                shape: Any = rr.Points2D([[0.0, 0.0]], radii=[s.radius], colors=color)
            else:
                local = np.asarray(s.vertices) - np.asarray(s.position)
                shape = rr.LineStrips2D([np.vstack((local, local[:1]))], colors=color, radii=0.08)
            rec.log(f"{path}/shape", shape, static=True)
            rec.log(
                f"{path}/velocity",
                rr.Arrows2D.from_fields(origins=[[0.0, 0.0]], colors=color, radii=0.06),
                static=True,
            )
        link_r = max(self.arm.link_radius, 0.15)
        statics = (
            ("world/arm/links", rr.LineStrips2D.from_fields(radii=link_r, colors=_ARM_COLOR)),
            ("world/arm/joints", rr.Points2D.from_fields(radii=0.3, colors=_JOINT_COLOR)),
            ("world/strip/configs", rr.LineStrips2D.from_fields(radii=0.05, colors=_STRIP_COLOR)),
            ("world/strip/path", rr.LineStrips2D.from_fields(radii=0.08, colors=_PATH_COLOR)),
            ("world/forces", rr.Arrows2D.from_fields(radii=0.05, colors=_FORCE_COLOR)),
            ("world/contacts", rr.Points2D.from_fields(radii=0.25, colors=_CONTACT_COLOR)),
        )
        for path, arch in statics:
            rec.log(path, arch, static=True)
        for name in ("min_clearance", "tick_ms", "strip_nodes", "fallbacks"):
            rec.log(f"metrics/{name}", rr.SeriesLines(names=name), static=True)

    # ------------------------------------------------------------------------------ per tick
    def log_tick(
        self,
        tick: int,
        sim_time: float,
        q: ArrayLike,
        *,
        strip: Any = None,
        events: Iterable[Any] = (),
        metrics: Mapping[str, float] | None = None,
    ) -> None:
        """Record one control tick.

        Args:
            tick: the tick index (timeline ``tick``).
            sim_time: simulated time (s, timeline ``sim_time``).
            q: ``(n,)`` the arm's configuration.
            strip: the replanner's strip (``.configs``, ``.workspace_forces()``) or None.
            events: this tick's events (``.kind``, ``.message``; optional ``.reason``,
                ``.seconds``).
            metrics: scalars to plot under ``metrics/<name>``, e.g. ``min_clearance``,
                ``tick_ms``; non-finite values are skipped. ``strip_nodes`` and the cumulative
                ``fallbacks`` are added from ``strip`` and ``events`` unless given.
        """
        if not self.enabled:
            return
        tick, sim_time = int(tick), float(sim_time)
        self._last_tick = (tick, sim_time)
        events = tuple(events)
        self._fallbacks += sum(1 for e in events if str(e.kind).startswith("fallback"))
        if events:
            self._log_events(tick, sim_time, events)
        new_contacts = self._new_contacts()
        if new_contacts or self._contact_backlog:
            self._log_contacts(tick, sim_time, new_contacts)
        values = dict(metrics or {})
        values.setdefault("strip_nodes", 0 if strip is None else len(strip.configs))
        values.setdefault("fallbacks", self._fallbacks)
        for name, v in values.items():
            v = float(v)
            if math.isfinite(v):
                self._column(self._scalars, f"metrics/{name}", "scalar").add(tick, sim_time, v)
        self._scalar_rows += 1
        if self._scalar_rows >= self._scalar_batch:
            self._queue(self._scalars)
            self._scalar_rows = 0
        if sim_time >= self._next_geometry:
            self._geometry_frame(tick, sim_time, np.asarray(q, dtype=float), strip)
            nxt = self._next_geometry + self._period  # keep the grid unless we fell behind it
            self._next_geometry = nxt if sim_time < nxt else sim_time + self._period
            self._log_contact_points(tick, sim_time)
            self._drain(0)  # a geometry tick sends nothing (unless the queue overflows)
        else:
            self._drain(self._sends_per_tick)

    def _column(self, table: dict[str, _Columns], entity: str, kind: str) -> _Columns:
        col = table.get(entity)
        if col is None:
            col = table[entity] = _Columns(entity, kind)
        return col

    def _queue(self, table: dict[str, _Columns], same_times: bool = False) -> None:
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
    def _split_obstacles(c: _Columns) -> list[_Columns]:
        pos = np.stack([r[0] for r in c.rows])  # (K, M, 2)
        vel = np.stack([r[1] for r in c.rows])
        out = []
        for i in range(pos.shape[1]):
            for entity, kind, data in (
                (f"world/obstacles/{i}", "translation", pos[:, i]),
                (f"world/obstacles/{i}/velocity", "vector", vel[:, i]),
            ):
                col = _Columns(entity, kind)
                col.rows, col.ticks, col.times, col.indexes = (
                    list(data),
                    c.ticks,
                    c.times,
                    c.indexes,
                )
                out.append(col)
        return out

    def _drain(self, budget: int) -> None:
        """Send ``budget`` queued batches, more if the queue is longer than a few batches."""
        assert self.rec is not None
        budget = max(budget, len(self._pending) - self._max_pending)
        for _ in range(min(budget, len(self._pending))):
            self._pending.popleft().send(self.rec)

    def _geometry_frame(self, tick: int, t: float, q: NDArray, strip: Any) -> None:
        g = self._geometry
        configs = None if strip is None else getattr(strip, "configs", None)
        c = np.zeros((0, self.arm.n)) if configs is None else np.asarray(configs, dtype=float)
        everything = self.arm.fk(np.vstack((q, c)))  # one fk call: the arm, then the strip
        joints, strip_arms = everything[0], everything[1:]
        self._column(g, "world/arm/links", "strip").add(tick, t, joints)
        self._column(g, "world/arm/joints", "points").add(tick, t, joints)
        if self.world is not None:
            if hasattr(self.world, "obstacle_arrays"):
                pos, vel = self.world.obstacle_arrays()
            else:
                states = self.world.obstacle_states()
                pos = np.array([s.position for s in states]).reshape(-1, 2)
                vel = np.array([s.velocity for s in states]).reshape(-1, 2)
            self._column(g, "world/obstacles", "obstacles").add(tick, t, (pos, vel))
        path_xy, arms = strip_arms[:, -1], strip_arms  # (N, 2), (N, n+1, 2)
        if len(arms) > self._max_strip_arms:  # evenly spaced faint arms, both ends kept
            arms = arms[np.linspace(0, len(arms) - 1, self._max_strip_arms).round().astype(int)]
        self._column(g, "world/strip/configs", "strips").add(tick, t, arms)
        self._column(g, "world/strip/path", "strip").add(tick, t, path_xy)
        forces = None
        if strip is not None and hasattr(strip, "workspace_forces"):
            forces = strip.workspace_forces()
        if forces is None:
            forces = (np.zeros((0, 2)), np.zeros((0, 2)))
        origins = np.asarray(forces[0], dtype=float).reshape(-1, 2)
        vectors = self._force_scale * np.asarray(forces[1], dtype=float).reshape(-1, 2)
        self._column(g, "world/forces", "arrows").add(tick, t, (origins, vectors))
        self._frames += 1
        if self._frames >= self._batch_frames:
            self._queue(g, same_times=True)
            self._frames = 0

    def _new_contacts(self) -> list[Any]:
        contacts = getattr(self.world, "contacts", None) if self.world is not None else None
        if not contacts or len(contacts) <= self._contacts_seen:
            return []
        new = list(contacts[self._contacts_seen :])
        self._contacts_seen = len(contacts)
        return new

    def _set_time(self, tick: int, t: float) -> None:
        if self._time_set != tick:
            assert self.rec is not None
            self.rec.set_time("tick", sequence=tick)
            self.rec.set_time("sim_time", duration=t)
            self._time_set = tick

    def _log_events(self, tick: int, t: float, events: tuple[Any, ...]) -> None:
        assert self.rec is not None
        self._set_time(tick, t)
        for e in events:
            text = f"[{e.kind}] {e.message}"
            reason = getattr(e, "reason", None)
            seconds = getattr(e, "seconds", None)
            if reason and reason not in text:
                text += f" (reason: {reason})"
            if seconds is not None and f"{1e3 * float(seconds):.1f} ms" not in text:
                text += f" [{1e3 * float(seconds):.1f} ms]"
            level = LEVELS.get(e.kind, rr.TextLogLevel.INFO)
            self.rec.log("events", rr.TextLog(text, level=level))

    def _log_contacts(self, tick: int, t: float, contacts: list[Any]) -> None:
        """One message per (link, obstacle) pair at most every ``CONTACT_LOG_INTERVAL`` s.

        A link pushing an obstacle touches it again and again (begin, separate, begin...): the
        touches in between are counted and reported with the next message or at :meth:`flush`.
        """
        assert self.rec is not None
        self._contact_points.extend(c.point for c in contacts)
        for c in contacts:
            self._contact_backlog.setdefault((c.link, c.obstacle), []).append(c)
        for pair in list(self._contact_backlog):
            last = self._contact_logged.get(pair, -math.inf)
            if t - last >= CONTACT_LOG_INTERVAL:
                self._report_contacts(tick, t, pair, self._contact_backlog.pop(pair))
                self._contact_logged[pair] = t

    def _report_contacts(self, tick: int, t: float, pair: tuple[int, int], cs: list) -> None:
        assert self.rec is not None
        self._set_time(tick, t)
        depth = max(float(c.depth) for c in cs)
        level = rr.TextLogLevel.WARN if depth <= CONTACT_GRAZE else rr.TextLogLevel.ERROR
        p = cs[0].point
        more = f", {len(cs)} touches until t = {cs[-1].time:.3f} s" if len(cs) > 1 else ""
        text = (
            f"[contact] link {pair[0]} touched obstacle {pair[1]} at ({p[0]:.2f}, {p[1]:.2f}), "
            f"t = {cs[0].time:.3f} s, depth {depth:.3f}{more}"
        )
        self.rec.log("events", rr.TextLog(text, level=level))

    def _log_contact_points(self, tick: int, t: float) -> None:
        if self._contact_points:
            assert self.rec is not None
            self._set_time(tick, t)
            self.rec.log("world/contacts", rr.Points2D(np.array(self._contact_points)))
            self._contact_points = []

    # ------------------------------------------------------------------------------ sinks
    def flush(self) -> None:
        """Send every buffered column and wait until the sinks have it."""
        if not self.enabled:
            return
        assert self.rec is not None
        tick, t = self._last_tick
        for pair in list(self._contact_backlog):
            self._report_contacts(tick, t, pair, self._contact_backlog.pop(pair))
        self._log_contact_points(tick, t)
        self._queue(self._geometry, same_times=True)
        self._queue(self._scalars)
        self._frames = self._scalar_rows = 0
        self._drain(len(self._pending))
        self.rec.flush()

    def close(self) -> None:
        """Flush, then close the sinks (the .rrd file gets its footer). Idempotent."""
        if self.rec is None or self._closed:
            return
        try:
            self.flush()
        finally:
            self._closed = True
            self.rec.disconnect()
            if self._server is not None:
                self._server.terminate()
                self._server.wait(timeout=10)
                self._server = None

    def wait_for_viewer(self) -> None:
        """With ``--serve``: keep the web viewer up until Ctrl-C (as Rerun's own examples do)."""
        if self._server is None:
            return
        print(f"web viewer still serving at {self.web_url} (Ctrl-C to stop)", flush=True)
        try:
            while self._server.poll() is None:
                time.sleep(0.5)
        except KeyboardInterrupt:
            print("Ctrl-C received: stopping the web viewer.", flush=True)

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @staticmethod
    def add_args(parser: argparse.ArgumentParser) -> None:
        """Add the recording options: ``--save PATH --spawn --connect [URL] --serve --no-record``.

        Like ``rr.script_add_args``, but the default (no viewer asked) is saving to
        ``logs/<name>.rrd``; a viewer and ``--save`` can be combined.
        """
        g = parser.add_argument_group("recording (Rerun)")
        g.add_argument(
            "--save",
            metavar="PATH",
            help="save to this .rrd (default without a viewer: logs/<name>.rrd)",
        )
        viewer = g.add_mutually_exclusive_group()
        viewer.add_argument("--spawn", action="store_true", help="spawn a native Rerun viewer")
        viewer.add_argument(
            "--connect",
            nargs="?",
            const="",
            metavar="URL",
            default=None,
            help="stream to a running viewer (default "
            f"rerun+http://127.0.0.1:{DEFAULT_GRPC_PORT}/proxy)",
        )
        viewer.add_argument(
            "--serve",
            action="store_true",
            help="host a web viewer on "
            f"http://127.0.0.1:{DEFAULT_WEB_PORT} (bound to 127.0.0.1 only)",
        )
        g.add_argument("--no-record", action="store_true", help="record nothing")

    @classmethod
    def from_args(
        cls,
        args: argparse.Namespace,
        arm: PlanarArm,
        world: Any = None,
        *,
        name: str = "dynamic",
        log_dir: str | Path = "logs",
        **kwargs: Any,
    ) -> Recorder:
        """A recorder with the sinks chosen by :meth:`add_args`' options (prints where to look)."""
        if getattr(args, "no_record", False):
            return cls(None, arm, world, **kwargs)
        rec = rr.RecordingStream(f"elastic_{name}", send_properties=True)
        sinks: list[Any] = []
        path = args.save
        viewer = args.spawn or args.connect is not None or args.serve
        if path is None and not viewer:
            path = str(Path(log_dir) / f"{name}.rrd")
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(path))
        server = None
        url = f"rerun+http://127.0.0.1:{DEFAULT_GRPC_PORT}/proxy"
        if args.spawn:
            rec.spawn(port=DEFAULT_GRPC_PORT, connect=False)
            sinks.append(rr.GrpcSink(url))
        elif args.connect is not None:
            sinks.append(rr.GrpcSink(args.connect or url))
        elif args.serve:
            server = _serve_web(DEFAULT_GRPC_PORT, DEFAULT_WEB_PORT)
            sinks.append(rr.GrpcSink(url))
        rec.set_sinks(*sinks, default_blueprint=default_blueprint())
        out = cls(rec, arm, world, **kwargs)
        out.path = None if path is None else Path(path)
        out._server = server
        if path is not None:
            print(f"recording to {path}", flush=True)
        if server is not None:
            out.web_url = f"http://127.0.0.1:{DEFAULT_WEB_PORT}/?url={quote(url, safe='')}"
            print(f"web viewer: {out.web_url}", flush=True)
        return out


def _rerun_executable() -> str | None:
    """The rerun viewer binary itself (the ``rerun`` script on PATH is a Python wrapper whose
    child would outlive a terminate())."""
    try:
        import rerun_cli

        binary = Path(rerun_cli.__file__).parent / "rerun"
        if binary.exists():
            return str(binary)
    except ImportError:
        pass
    return shutil.which("rerun")


def _serve_web(grpc_port: int, web_port: int) -> subprocess.Popen[bytes]:
    """Start ``rerun --serve-web`` bound to 127.0.0.1 (the SDK's own server binds 0.0.0.0)."""
    exe = _rerun_executable()
    if exe is None:
        raise InputError("--serve needs the rerun viewer (rerun-sdk's rerun_cli) installed")
    cmd = [exe, "--bind", "127.0.0.1", "--serve-web", "--port", str(grpc_port),
           "--web-viewer-port", str(web_port)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(1.0)  # let it bind before the SDK connects (the SDK also retries)
    if proc.poll() is not None:
        raise InputError(f"`{' '.join(cmd)}` exited with {proc.returncode}: is the port taken?")
    return proc
