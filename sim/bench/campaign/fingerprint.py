"""What identifies a campaign's results: the code that computed them, each episode, the campaign.

- :func:`code_version`: a SHA-256 over the source of the packages that compute an episode
  (``elastic``, ``bezier``, ``sim``) and the versions of the libraries they call. Two processes
  with the same value run the same code (an installed copy and an editable checkout of the same
  commit agree; an uncommitted edit does not).
- :func:`episode_key`: a digest of everything in a :class:`~sim.bench.campaign.jobs.Job` but
  its ``index`` (the strategy and the full :class:`~sim.episode.EpisodeConfig`), so a stored
  result is found again whatever order the jobs are listed in.
- :func:`campaign_identity`: the code version, the campaign's ``meta`` without the keys that
  only say where it ran (:data:`EXECUTION_KEYS`) and a digest of its episode keys in order. A
  resume is accepted only when the identity is the same (:mod:`sim.bench.campaign.store`).
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.metadata
import json
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from sim.bench.campaign.jobs import Job

CODE_PACKAGES: tuple[str, ...] = ("elastic", "bezier", "sim")
"""The packages whose source determines an episode's result."""
LIBRARIES: tuple[str, ...] = ("numpy", "scipy", "pymunk", "ompl", "ruckig")
"""Distributions whose versions are part of :func:`code_version` (absent ones count as absent)."""
EXECUTION_KEYS: frozenset[str] = frozenset({"executor", "workers", "dask"})
"""Keys of the campaign's ``meta`` that say where it ran, not what it computed."""


def _digest(obj: Any) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


@functools.cache
def code_version() -> str:
    """SHA-256 (hex) of the ``*.py`` files of :data:`CODE_PACKAGES` (paths and contents, in
    path order) and the installed versions of :data:`LIBRARIES`; computed once per process."""
    h = hashlib.sha256()
    for name in CODE_PACKAGES:
        root = Path(importlib.import_module(name).__file__ or "").parent
        for path in sorted(root.rglob("*.py")):
            h.update(f"{name}/{path.relative_to(root).as_posix()}\0".encode())
            h.update(path.read_bytes())
            h.update(b"\0")
    for lib in LIBRARIES:
        try:
            version = importlib.metadata.version(lib)
        except importlib.metadata.PackageNotFoundError:
            version = "absent"
        h.update(f"{lib}=={version}\0".encode())
    return h.hexdigest()


def episode_key(job: Job) -> str:
    """A 24-hex-digit digest of ``job`` without its ``index`` (what determines the episode)."""
    fields = {k: v for k, v in asdict(job).items() if k != "index"}
    return _digest(fields)[:24]


def campaign_identity(meta: dict[str, Any], keys: Sequence[str]) -> dict[str, Any]:
    """``{"code", "meta", "episodes", "episodes_digest"}``: equal for two runs exactly when they
    compute the same episodes with the same code (``meta`` without :data:`EXECUTION_KEYS`)."""
    return {
        "code": code_version(),
        "meta": json.loads(
            json.dumps({k: v for k, v in meta.items() if k not in EXECUTION_KEYS}, default=repr)
        ),
        "episodes": len(keys),
        "episodes_digest": _digest(list(keys)),
    }


def identity_digest(identity: dict[str, Any]) -> str:
    """SHA-256 (hex) of a :func:`campaign_identity`."""
    return _digest(identity)


def identity_difference(old: dict[str, Any], new: dict[str, Any]) -> str:
    """What differs between two identities, in words: ``"episodes 2 -> 3, code version"``."""
    parts = []
    old_meta, new_meta = old.get("meta", {}), new.get("meta", {})
    for k in sorted(set(old_meta) | set(new_meta)):
        if old_meta.get(k) != new_meta.get(k):
            parts.append(f"{k} {_short(old_meta.get(k))} -> {_short(new_meta.get(k))}")
    if old.get("code") != new.get("code"):
        parts.append(f"code version {str(old.get('code'))[:12]} -> {str(new.get('code'))[:12]}")
    if not parts and old.get("episodes_digest") != new.get("episodes_digest"):
        parts.append(f"the episodes ({old.get('episodes')} -> {new.get('episodes')})")
    return ", ".join(parts) or "the format"


def _short(v: Any) -> str:
    text = json.dumps(v, default=repr)
    return text if len(text) <= 40 else text[:37] + "..."
