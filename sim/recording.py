"""Reading a recording back: what a run's ``.rrd`` holds (duration, ticks, events, clearance),
a copy cut at a time, and the project's blueprint for it.

Damaged files are read as far as they go. A run that was killed (SIGKILL, a crash) leaves a file
without its footer: it is read by scanning it whole. A file cut inside a message (a copy cut
short) cannot be opened by rerun-sdk at all: its complete messages are first copied out with
Rerun's own ``rerun rrd filter --continue-on-error`` into a temporary file. Either way the
summary says what happened (:attr:`RecordingFile.note`).
"""

from __future__ import annotations

import math
import subprocess
import tempfile
import warnings
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from numpy.typing import NDArray
from rerun.chunk import Chunk, LazyChunkStream, RrdReader, StoreEntry

from elastic.errors import InputError
from sim import schema
from sim.viewer import rerun_binary

SALVAGE_TIMEOUT = 120.0  # s for `rerun rrd filter` to copy a cut file's complete messages


@dataclass(frozen=True)
class RecordingFile:
    """An opened recording.

    Attributes:
        path: the file given.
        readable: the file read: ``path``, or a salvaged copy of a cut file (temporary).
        application_id, recording_id: the recording's ids.
        note: what was wrong with the file and how it was read, or None.
    """

    path: Path
    readable: Path
    reader: RrdReader
    application_id: str
    recording_id: str
    note: str | None

    def chunks(self) -> LazyChunkStream:
        """Every chunk of the file (through its footer's index when it has one)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # rerun warns about a missing footer: that is the note
            try:
                return self.reader.store().stream()
            except RuntimeError:  # no footer: no index; read the file from the start
                return self.reader.stream()


def _reader(path: Path) -> tuple[RrdReader, list[StoreEntry], bool]:
    """The reader, its recordings, and whether the file has its footer."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reader = RrdReader(str(path))
        recordings = reader.recordings()
    footerless = any("footer" in str(w.message) for w in caught)
    return reader, recordings, not footerless


def _salvage(path: Path, out: Path) -> Path:
    """Copy the complete messages of a cut file to ``out`` (Rerun's own tool)."""
    cmd = [rerun_binary(), "rrd", "filter", "--continue-on-error", "-o", str(out), str(path)]
    try:
        done = subprocess.run(cmd, capture_output=True, timeout=SALVAGE_TIMEOUT, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise InputError(f"{path} is not a readable Rerun recording ({exc})") from None
    if done.returncode != 0 or not out.is_file():
        raise InputError(f"{path} is not a readable Rerun recording (not even in part)")
    return out


@contextmanager
def open_recording(path: str | Path) -> Iterator[RecordingFile]:
    """Open a recording for reading (a context manager: a salvaged copy lives inside it).

    Raises:
        InputError: no such file, not a Rerun recording (not even in part), or no recording in
            it (only blueprints).
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"no recording at {p} (expected an .rrd file written by sim.record)")
    with tempfile.TemporaryDirectory(prefix="sim-recording-") as tmp:
        readable, note = p, None
        try:
            reader, recordings, footer = _reader(p)
        except (RuntimeError, ValueError) as exc:
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            readable = _salvage(p, Path(tmp) / "salvaged.rrd")
            try:
                reader, recordings, footer = _reader(readable)
            except (RuntimeError, ValueError):
                raise InputError(f"{p} is not a readable Rerun recording: {first}") from None
            note = (
                f"{p} is cut short (its last message is incomplete): read the complete messages "
                "before the cut"
            )
        if not recordings:
            raise InputError(
                f"{p} holds no recording (empty, cut before its first message, or blueprints only)"
            )
        if note is None and not footer:
            note = (
                f"{p} has no footer (the run did not close it: killed?): read by scanning the file"
            )
        entry = recordings[0]
        yield RecordingFile(p, readable, reader, entry.application_id, entry.recording_id, note)


# ---------------------------------------------------------------------------------- summary
@dataclass(frozen=True)
class LoggedEvent:
    """One ``events`` TextLog row: sim time (s), level (``INFO``...), kind (from ``[kind]``)."""

    time: float
    level: str
    kind: str
    text: str


@dataclass
class RecordingSummary:
    """What a recording holds (times in s of ``sim_time``, clearances in length units)."""

    path: Path
    application_id: str
    recording_id: str
    note: str | None = None
    duration: float = 0.0
    ticks: int = 0
    events: list[LoggedEvent] = field(default_factory=list)
    clearance_time: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    clearance: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    entities: list[str] = field(default_factory=list)

    @property
    def counts(self) -> Counter[str]:
        """Events per kind."""
        return Counter(e.kind for e in self.events)

    def clearance_bins(self, bins: int = 10) -> list[tuple[float, float, float]]:
        """``(t0, t1, min clearance)`` over ``bins`` equal spans of the run (empty ones skipped)."""
        if not len(self.clearance):
            return []
        end = max(self.duration, float(self.clearance_time.max()))
        edges = np.linspace(0.0, end if end > 0 else 1.0, bins + 1)
        which = np.clip(np.searchsorted(edges, self.clearance_time, side="right") - 1, 0, bins - 1)
        out = []
        for b in range(bins):
            sel = which == b
            if sel.any():
                out.append((float(edges[b]), float(edges[b + 1]), float(self.clearance[sel].min())))
        return out

    def lines(self, bins: int = 10, max_events: int = 40) -> list[str]:
        """The human-readable summary printed by ``sim.review --summary``."""
        c = self.counts
        out = [f"{self.path}: application {self.application_id}, recording {self.recording_id}"]
        if self.note:
            out.append(f"note: {self.note}")
        out += [
            f"duration {self.duration:.3f} s simulated, {self.ticks} ticks, "
            f"{len(self.entities)} entities",
            f"events {len(self.events)}: strip breaks {c['strip_broken']}, fallbacks planned "
            f"{c['fallback_planned']}, failed {c['fallback_failed']}, goal occupied "
            f"{c['goal_occupied']}, contacts {c['contact']}, holds {c['hold']}, evasions "
            f"{c['evade']}, goals reached {c['goal_reached']}",
        ]
        out += self._clearance_lines(bins)
        if self.events:
            out.append("event log:")
            for e in self.events[:max_events]:
                out.append(f"  {e.time:8.3f} s  {e.level:<5}  {e.text}")
            if len(self.events) > max_events:
                out.append(f"  ... {len(self.events) - max_events} more events")
        return out

    def _clearance_lines(self, bins: int) -> list[str]:
        if not len(self.clearance):
            return ["min clearance: not recorded"]
        i = int(np.argmin(self.clearance))
        out = [
            f"min clearance {self.clearance[i]:.3f} at t = {self.clearance_time[i]:.3f} s "
            f"(over {len(self.clearance)} samples)"
        ]
        for t0, t1, m in self.clearance_bins(bins):
            bar = "#" * max(0, min(40, round(4 * m))) if math.isfinite(m) else ""
            flag = "  <- penetration" if m < 0 else ""
            out.append(f"  t {t0:7.2f} - {t1:7.2f} s  min clearance {m:8.3f} {bar}{flag}")
        return out


def _seconds(column: pa.Array) -> NDArray[np.float64]:
    """A ``duration[ns]`` index column as float seconds."""
    return np.asarray(pc.cast(column, pa.int64()), dtype=np.float64) * 1e-9


def _one_per_row(column: pa.Array) -> list[Any]:
    """The first value of each row of a list column (None for an empty row)."""
    return [v[0] if v else None for v in column.to_pylist()]


class _Collector:
    """Accumulates a summary from the chunks of one recording."""

    def __init__(self, out: RecordingSummary) -> None:
        self.out = out
        self.ticks: list[NDArray[np.int64]] = []
        self.clear_t: list[NDArray[np.float64]] = []
        self.clear_v: list[NDArray[np.float64]] = []
        self.entities: set[str] = set()

    def add(self, ch: Chunk) -> None:
        self.entities.add(ch.entity_path)
        if ch.is_static or schema.SIM_TIME not in ch.timeline_names:
            return
        rb = ch.to_record_batch()
        names = rb.schema.names
        t = _seconds(rb.column(schema.SIM_TIME))
        if len(t):
            self.out.duration = max(self.out.duration, float(t.max()))
        entity = ch.entity_path
        if entity.startswith(f"/{schema.METRICS}/") and schema.TICK in names:
            self.ticks.append(np.asarray(rb.column(schema.TICK), dtype=np.int64))
        if entity == f"/{schema.metric_path('min_clearance')}" and "Scalars:scalars" in names:
            rows = _one_per_row(rb.column("Scalars:scalars"))
            self.clear_t.append(t)
            self.clear_v.append(np.array([np.nan if x is None else x for x in rows], dtype=float))
        if entity == f"/{schema.EVENTS}" and "TextLog:text" in names:
            texts = _one_per_row(rb.column("TextLog:text"))
            has_level = "TextLog:level" in names
            levels = _one_per_row(rb.column("TextLog:level")) if has_level else [None] * len(t)
            for ti, text, level in zip(t, texts, levels, strict=True):
                if text is not None:
                    kind = schema.event_kind(text)
                    self.out.events.append(LoggedEvent(float(ti), level or "INFO", kind, text))

    def finish(self) -> RecordingSummary:
        out = self.out
        out.entities = sorted(e for e in self.entities if not e.startswith("/__"))
        if self.ticks:
            out.ticks = len(np.unique(np.concatenate(self.ticks)))
        if self.clear_t:
            ct, cv = np.concatenate(self.clear_t), np.concatenate(self.clear_v)
            order = np.argsort(ct, kind="stable")
            keep = np.isfinite(cv[order])
            out.clearance_time, out.clearance = ct[order][keep], cv[order][keep]
        out.events.sort(key=lambda e: e.time)
        return out


def read_recording(path: str | Path) -> RecordingSummary:
    """Read a recording's duration, ticks, events and clearance back from the ``.rrd``.

    ``duration`` is the largest ``sim_time`` of any row; ``ticks`` the number of distinct
    ``tick`` values of the ``metrics/*`` scalars (logged once per control tick).
    """
    with open_recording(path) as rf:
        summary = RecordingSummary(Path(path), rf.application_id, rf.recording_id, rf.note)
        collector = _Collector(summary)
        for ch in rf.chunks():
            collector.add(ch)
    return collector.finish()


def trim_recording(path: str | Path, until: float, out: str | Path) -> Path:
    """Write the part of a recording with ``sim_time <= until`` (s) to ``out``; static data and
    rows without a ``sim_time`` are kept. Same application and recording id as the input."""
    if not math.isfinite(until) or until < 0:
        raise InputError(f"the time to cut at must be a finite number of seconds >= 0, got {until}")
    limit = pa.scalar(round(until * 1e9), pa.duration("ns"))

    def cut(ch: Chunk) -> list[Chunk]:
        if ch.is_static or schema.SIM_TIME not in ch.timeline_names:
            return [ch]
        rb = ch.to_record_batch()
        keep = pc.less_equal(rb.column(schema.SIM_TIME), limit)
        if pc.all(keep).as_py():
            return [ch]
        rb = rb.filter(keep)
        return Chunk.from_record_batch(rb) if rb.num_rows else []

    out = Path(out)
    with open_recording(path) as rf:
        rf.chunks().flat_map(cut).write_rrd(
            str(out), application_id=rf.application_id, recording_id=rf.recording_id
        )
    return out


def save_blueprint(application_id: str, out: str | Path, *, follow: bool = False) -> Path:
    """The project's blueprint (:func:`sim.schema.default_blueprint`) as an ``.rbl`` for
    ``application_id`` (the viewer applies a blueprint to recordings of the same application)."""
    out = Path(out)
    schema.default_blueprint(follow=follow).save(application_id, str(out))
    return out
