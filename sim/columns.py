"""Buffered columns for the recorder: the rows of one entity, collected tick by tick and sent to
Rerun in one ``send_columns`` call, so that a control tick does not pay an ``rr.log`` per entity;
and the queue of full batches (:class:`ColumnQueue`), sent a few per tick."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
import rerun as rr

from sim.schema import SIM_TIME, TICK, obstacle_path, prediction_path


class Columns:
    """Rows of one entity's data with their times, sent as one ``send_columns`` call.

    ``kind`` says how rows become Rerun columns: ``scalar`` (float), ``translation`` ((2,)),
    ``vector`` ((2,)), ``points`` ((K, 2)), ``strip`` ((P, 2), empty for nothing drawn),
    ``strips`` ((N, P, 2)), ``arrows`` (origins (K, 2), vectors (K, 2)); ``obstacles`` rows are
    split per obstacle before sending (:func:`split_obstacles`).
    """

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
            rr.TimeColumn(TICK, sequence=np.asarray(self.ticks, dtype=np.int64)),
            rr.TimeColumn(SIM_TIME, duration=np.asarray(self.times, dtype=float)),
        ]


def column(table: dict[str, Columns], entity: str, kind: str) -> Columns:
    """``table[entity]``, a new empty :class:`Columns` of ``kind`` if there is none yet."""
    col = table.get(entity)
    if col is None:
        col = table[entity] = Columns(entity, kind)
    return col


def split_obstacles(c: Columns) -> list[Columns]:
    """One ``obstacles`` column (each row: positions ``(M, 2)``, velocities ``(M, 2)``, the
    ``M`` predicted paths ``(P, 2)`` or ``(0, 2)``) as three columns per obstacle: its
    translation, its velocity arrow and its predicted path, with ``c``'s times."""
    pos = np.stack([r[0] for r in c.rows])  # (K, M, 2)
    vel = np.stack([r[1] for r in c.rows])
    out = []
    for i in range(pos.shape[1]):
        path = obstacle_path(i)
        predicted = [r[2][i] for r in c.rows]  # (P, 2) or (0, 2) each
        for entity, kind, data in (
            (path, "translation", pos[:, i]),
            (f"{path}/velocity", "vector", vel[:, i]),
            (prediction_path(i), "strip", predicted),
        ):
            col = Columns(entity, kind)
            col.rows, col.ticks, col.times = list(data), c.ticks, c.times
            col.indexes = c.indexes
            out.append(col)
    return out


class ColumnQueue:
    """Full batches of columns waiting to be sent.

    :meth:`drain` sends a budget of them, more when the queue is longer than its bound (at
    least 64 columns, grown to 4 batches' worth): the queue never grows without limit.
    """

    def __init__(self) -> None:
        self._pending: deque[Columns] = deque()
        self._max_pending = 64

    def __len__(self) -> int:
        return len(self._pending)

    def put(self, table: dict[str, Columns], same_times: bool = False) -> None:
        """Queue every non-empty column of ``table`` and empty it. ``same_times``: every column
        has one row per geometry frame, so they share one set of time columns, and an
        ``obstacles`` column is split per obstacle (:func:`split_obstacles`)."""
        cols = [c for c in table.values() if c.rows]
        if same_times and cols:
            shared = cols[0].time_columns()
            expanded = []
            for c in cols:
                c.indexes = shared
                if c.kind == "obstacles":  # one frame row of all obstacles -> per-obstacle
                    expanded.extend(split_obstacles(c))
                else:
                    expanded.append(c)
            cols = expanded
        self._pending.extend(cols)
        self._max_pending = max(self._max_pending, 4 * len(cols))
        table.clear()

    def drain(self, rec: rr.RecordingStream, budget: int) -> None:
        """Send ``budget`` queued columns, more if the queue is longer than its bound."""
        budget = max(budget, len(self._pending) - self._max_pending)
        for _ in range(min(budget, len(self._pending))):
            self._pending.popleft().send(rec)
