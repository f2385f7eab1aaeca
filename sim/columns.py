"""Buffered columns for the recorder: the rows of one entity, collected tick by tick and sent to
Rerun in one ``send_columns`` call, so that a control tick does not pay an ``rr.log`` per entity."""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr

from sim.schema import SIM_TIME, TICK


class Columns:
    """Rows of one entity's data with their times, sent as one ``send_columns`` call.

    ``kind`` says how rows become Rerun columns: ``scalar`` (float), ``translation`` ((2,)),
    ``vector`` ((2,)), ``points`` ((K, 2)), ``strip`` ((P, 2), empty for nothing drawn),
    ``strips`` ((N, P, 2)), ``arrows`` (origins (K, 2), vectors (K, 2)).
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
