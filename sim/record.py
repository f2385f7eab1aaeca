"""The Rerun recorder: what the world, the arm and the controller did, on timelines ``tick`` and
``sim_time``, under the entity paths of :mod:`sim.schema`.

Cost control (a control tick must not wait on logging): geometry is sampled at ``geometry_hz``
of simulated time (default 30 Hz) and, like the scalars, buffered as columns
(:class:`sim.columns.Columns`) and sent with ``send_columns`` in batches; at most
``sends_per_tick`` batches go out per :meth:`Recorder.log_tick`, so no tick pays for a whole
batch (:class:`sim.columns.ColumnQueue`). Only rare things (events, contacts) are logged
directly; contact messages are rate-limited per link/obstacle pair
(:mod:`sim.record_contacts`), every touch counted. The static geometry and the styles are logged
once (:mod:`sim.record_static`).

The recorder reads the arm, ``q``, the :class:`~sim.world.World` (static geometry, obstacle
states, contacts), the controller's strip (:class:`~sim.controller.StripView`, or None) and
events (:class:`~sim.controller.EventRecord`). Which sinks it writes to (a file, a viewer) is
chosen by :mod:`sim.sinks`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr
from numpy.typing import ArrayLike, NDArray

from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.validate import positive
from sim import schema
from sim.columns import ColumnQueue, Columns, column
from sim.controller import EventRecord, StripView
from sim.record_contacts import CONTACT_LOG_INTERVAL, ContactReporter
from sim.record_static import log_static

if TYPE_CHECKING:
    from sim.world import World

__all__ = ["CONTACT_LOG_INTERVAL", "Recorder", "predicted_paths"]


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
        self._pending = ColumnQueue()
        self._fallbacks = 0
        self._contacts = ContactReporter(self._emit)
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
            log_static(self._stream(), world)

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
        new_contacts = self._contacts.new([] if self.world is None else self.world.contacts)
        if new_contacts or self._contacts.pending:
            self._contacts.log(tick, sim_time, new_contacts)
        values = dict(metrics or {})
        values.setdefault("strip_nodes", 0 if strip is None else len(strip.configs))
        values.setdefault("fallbacks", self._fallbacks)
        self._add_scalars(tick, sim_time, values)
        if sim_time >= self._next_geometry:
            self._geometry_frame(tick, sim_time, np.asarray(q, dtype=float), strip)
            nxt = self._next_geometry + self._period  # keep the grid unless we fell behind it
            self._next_geometry = nxt if sim_time < nxt else sim_time + self._period
            self._contacts.log_points(tick, sim_time)
            self._drain(0)  # a geometry tick sends nothing (unless the queue overflows)
        else:
            self._drain(self._sends_per_tick)

    def _add_scalars(self, tick: int, t: float, values: Mapping[str, float]) -> None:
        for name, v in values.items():
            v = float(v)
            if math.isfinite(v):
                column(self._scalars, schema.metric_path(name), "scalar").add(tick, t, v)
        self._scalar_rows += 1
        if self._scalar_rows >= self._scalar_batch:
            self._pending.put(self._scalars)
            self._scalar_rows = 0

    def _drain(self, budget: int) -> None:
        """Send ``budget`` queued batches, more if the queue is longer than a few batches."""
        self._pending.drain(self._stream(), budget)

    def _geometry_frame(self, tick: int, t: float, q: NDArray, strip: StripView | None) -> None:
        g = self._geometry
        c = np.zeros((0, self.arm.n)) if strip is None else np.asarray(strip.configs, dtype=float)
        everything = self.arm.fk(np.vstack((q, c)))  # one fk call: the arm, then the strip
        joints, strip_arms = everything[0], everything[1:]
        links = np.stack((joints[:-1], joints[1:]), axis=1)  # (n, 2, 2): link i's two joints
        column(g, schema.ARM_LINKS, "strips").add(tick, t, links)
        column(g, schema.ARM_JOINTS, "points").add(tick, t, joints)
        if self.world is not None:
            pos, vel = self.world.obstacle_arrays()  # positions (M, 2), velocities (M, 2)
            predicted = predicted_paths(self.world.snapshot())
            column(g, schema.OBSTACLES, "obstacles").add(tick, t, (pos, vel, predicted))
        path_xy, arms = strip_arms[:, -1], strip_arms  # (N, 2), (N, n+1, 2)
        if len(arms) > self._max_strip_arms:  # evenly spaced faint arms, both ends kept
            arms = arms[np.linspace(0, len(arms) - 1, self._max_strip_arms).round().astype(int)]
        column(g, schema.STRIP_CONFIGS, "strips").add(tick, t, arms)
        column(g, schema.STRIP_PATH, "strip").add(tick, t, path_xy)
        if strip is None:
            origins, vectors = np.zeros((0, 2)), np.zeros((0, 2))
        else:
            points, forces = strip.workspace_forces()
            origins = np.asarray(points, dtype=float).reshape(-1, 2)
            vectors = self._force_scale * np.asarray(forces, dtype=float).reshape(-1, 2)
        column(g, schema.FORCES, "arrows").add(tick, t, (origins, vectors))
        self._frames += 1
        if self._frames >= self._batch_frames:
            self._pending.put(g, same_times=True)
            self._frames = 0

    def _set_time(self, tick: int, t: float) -> None:
        if self._time_set != tick:
            rec = self._stream()
            rec.set_time(schema.TICK, sequence=tick)
            rec.set_time(schema.SIM_TIME, duration=t)
            self._time_set = tick

    def _emit(self, tick: int, t: float, entity: str, archetype: Any) -> None:
        """Log ``archetype`` under ``entity`` at ``tick`` / ``t`` (rare things: contacts)."""
        self._set_time(tick, t)
        self._stream().log(entity, archetype)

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

    # ------------------------------------------------------------------------------ sinks
    def flush(self) -> None:
        """Send every buffered column and wait until the sinks have it."""
        if not self.enabled:
            return
        tick, t = self._last_tick
        self._contacts.flush(tick, t)
        self._pending.put(self._geometry, same_times=True)
        self._pending.put(self._scalars)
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
