"""The campaign's results on disk: one JSON line per finished episode, appended and fsync'ed.

``<out-dir>/bench-campaign.jsonl`` (:data:`STORE_NAME`) starts with a header line
``{"format", "campaign", "identity"}`` (the identity of
:func:`~sim.bench.campaign.fingerprint.campaign_identity` and its digest), written whole (a
temporary file renamed into place); every later line is ``{"key", "record"}``, the
:func:`~sim.bench.campaign.fingerprint.episode_key` of a job and its record (an error record,
with ``"error"``, when its worker died on every attempt). Lines are only appended, each batch
in one ``write`` followed by ``fsync``, so a crash, SIGKILL or power loss leaves every line but
perhaps the last one whole:

- a last line that does not parse or lacks its newline is *torn*: :meth:`EpisodeStore.open`
  cuts it off and its episode is run again;
- a damaged line before the last cannot come from a crash: the file is refused.

A resume (``resume=True``) keeps the finished episodes when the header's identity equals this
campaign's, and refuses the file otherwise (:class:`StoreMismatchError`, saying what differs).
Error records are not finished episodes: a resume runs them again. Without ``resume`` the file
is replaced by a new one. While a campaign writes the file it holds an exclusive ``flock`` on
it: a second campaign on the same directory is refused (:class:`StoreLockedError`).

Every record handed out (:meth:`EpisodeStore.records`) is the JSON read back, so a report built
from a resumed store equals one built from an uninterrupted run's.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from elastic.errors import InputError
from sim.bench.campaign.fingerprint import identity_difference, identity_digest

try:  # POSIX; elsewhere the store works without the lock
    import fcntl
except ImportError:  # pragma: no cover - not on Linux
    fcntl = None  # type: ignore[assignment]

STORE_NAME = "bench-campaign.jsonl"
FORMAT = "elastic-strips campaign episodes, v1"


class StoreError(InputError):
    """The store cannot be used (damaged, locked or of another campaign); the message says why."""


class StoreMismatchError(StoreError):
    """``--resume`` with a store written by a different campaign (other arguments or code)."""


class StoreLockedError(StoreError):
    """Another campaign is writing this store."""


def _line(obj: dict[str, Any]) -> bytes:
    return (json.dumps(obj, separators=(",", ":")) + "\n").encode()


def _parse(raw: bytes, header: bool) -> dict[str, Any] | None:
    """The JSON object of a whole line (a header, or ``{"key", "record"}``), else None."""
    if not raw.endswith(b"\n"):
        return None
    try:
        obj = json.loads(raw)
    except ValueError:
        return None
    if not isinstance(obj, dict):
        return None
    if not header and not (isinstance(obj.get("key"), str) and isinstance(obj.get("record"), dict)):
        return None
    return obj


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class EpisodeStore:
    """An open store (use :meth:`open`; a context manager that closes and unlocks it).

    Attributes:
        path: the JSON-lines file.
        finished: episode key -> record of every finished episode (JSON read back).
        errors: episode key -> error record of the episodes that have no result yet.
        torn: a torn last line was cut off when the store was opened.
    """

    def __init__(self, path: Path, fd: int) -> None:
        self.path = path
        self._fd = fd
        self.finished: dict[str, dict[str, Any]] = {}
        self.errors: dict[str, dict[str, Any]] = {}
        self.torn = False

    @classmethod
    def open(cls, path: Path, identity: dict[str, Any], resume: bool) -> EpisodeStore:
        """Open ``path`` for the campaign ``identity``: continue it (``resume`` and a file with
        the same identity), or start a new file (``resume`` without a file, or not ``resume``).

        Raises:
            StoreMismatchError: ``resume`` and the file holds another campaign.
            StoreLockedError: another campaign holds the file.
            StoreError: the file is damaged before its last line, or is no campaign store.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        if resume and path.exists():
            fd = cls._locked(path)
            store = cls(path, fd)
            try:
                store._load(identity)
            except BaseException:
                store.close()
                raise
            return store
        if path.exists():
            os.close(cls._locked(path))  # refuse to replace a file another campaign writes
        header = {"format": FORMAT, "campaign": identity_digest(identity), "identity": identity}
        tmp = path.with_name(path.name + ".new")
        with open(tmp, "wb") as f:
            f.write(_line(header))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        _fsync_dir(path.parent)
        return cls(path, cls._locked(path))

    @staticmethod
    def _locked(path: Path) -> int:
        fd = os.open(path, os.O_RDWR | os.O_APPEND)
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise StoreLockedError(
                    f"{path} is being written by another campaign: wait for it or use another "
                    "--out-dir"
                ) from None
        return fd

    def _load(self, identity: dict[str, Any]) -> None:
        parts = self.path.read_bytes().split(b"\n")
        # Each line with its newline; a last line without one is torn, whatever it holds.
        lines = [p + b"\n" for p in parts[:-1]] + ([parts[-1]] if parts[-1] else [])
        parsed: list[dict[str, Any]] = []
        good = 0  # bytes of the whole lines before the current one
        for i, raw in enumerate(lines):
            entry = _parse(raw, header=i == 0)
            if entry is None and i == len(lines) - 1 and i > 0:
                self.torn = True  # a torn last line: cut off below, its episode reruns
                break
            if entry is None:
                raise StoreError(
                    f"{self.path}: line {i + 1} of {len(lines)} is damaged (a crash can tear "
                    "only the last line); remove the file to start over"
                )
            parsed.append(entry)
            good += len(raw)
        if not parsed:
            raise StoreError(f"{self.path}: empty, no campaign header; remove it to start over")
        self._check_header(parsed[0], identity)
        if self.torn:
            os.truncate(self.path, good)
            os.fsync(self._fd)
        for entry in parsed[1:]:
            self._remember(entry["key"], entry["record"])

    def _check_header(self, header: dict[str, Any], identity: dict[str, Any]) -> None:
        if header.get("format") != FORMAT:
            raise StoreError(f"{self.path} is not a campaign store of this format ({FORMAT})")
        if header.get("campaign") != identity_digest(identity):
            raise StoreMismatchError(
                f"--resume: {self.path} holds another campaign (differs in "
                f"{identity_difference(header.get('identity', {}), identity)}); rerun with its "
                "arguments and code, or without --resume to start over"
            )

    def _remember(self, key: str, record: dict[str, Any]) -> None:
        if "error" in record:
            if key not in self.finished:
                self.errors[key] = record
            return
        self.finished[key] = record
        self.errors.pop(key, None)

    def append(self, items: Iterable[tuple[str, dict[str, Any]]]) -> None:
        """Append ``(key, record)`` pairs in one write, then ``fsync`` (a no-op when empty)."""
        encoded = [_line({"key": k, "record": r}) for k, r in items]
        if not encoded:
            return
        blob = b"".join(encoded)
        view = memoryview(blob)
        while view:
            view = view[os.write(self._fd, view) :]
        os.fsync(self._fd)
        for raw in encoded:
            entry = json.loads(raw)
            self._remember(entry["key"], entry["record"])

    def records(self, keys: Sequence[str]) -> list[dict[str, Any]]:
        """The record of each key (finished, else its error record), in the order of ``keys``.

        Raises:
            KeyError: a key with neither (its episode has not run).
        """
        out = []
        for k in keys:
            rec = self.finished.get(k) or self.errors.get(k)
            if rec is None:
                raise KeyError(f"episode {k} has no record in {self.path}")
            out.append(rec)
        return out

    def close(self) -> None:
        """Unlock and close the file (idempotent)."""
        if self._fd >= 0:
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> EpisodeStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
