"""The wire format between the ``fabrics`` controller and its worker process (both sides).

This module imports only the standard library and numpy: the worker runs it in the fabrics venv
(numpy < 2, no project installed), the controller in the project's environment.

Every message is one *frame*: a 4-byte little-endian payload length, then the payload, whose
first byte is its kind. One request, one answer, in order:

==========  =========  ==================================================================
request     answer     payload after the kind byte
==========  =========  ==================================================================
``S``       ``R``      setup / ready: UTF-8 JSON (once, at start: :func:`setup_message`)
``T``       ``A``      tick / action: float64 arrays (:func:`encode_tick`, :func:`encode_action`)
``K``       ``P``      kinematics probe / points: ``q (n,)`` -> the collision points ``(P, 2)``
``Q``       (none)     quit: the worker exits 0
(any)       ``E``      error: UTF-8 text (a traceback); the worker exits 1 after sending it
==========  =========  ==================================================================

A tick request is ``q (n), qdot (n), goal (n)`` then ``M`` obstacles as rows ``(x, y, vx, vy,
r)``: ``8 (3 n + 5 M)`` bytes, 368 for the paper's arm among 8 obstacles. An action is ``qddot
(n)``, the magnitude ``|qddot|`` the planner computed before any cut-off (fabrics returns exactly
zero above 1e6 and below 1e-6) and the worker's wall time of ``compute_action`` (s).
"""

from __future__ import annotations

import json
import struct
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

PROTOCOL = 1
"""Version of this format; the setup carries it and the worker refuses another."""
SETUP, READY, TICK, ACTION, PROBE, POINTS, QUIT, ERROR = (
    b"S", b"R", b"T", b"A", b"K", b"P", b"Q", b"E",
)  # fmt: skip
OBSTACLE_FIELDS = 5  # x, y, vx, vy, radius
_HEADER = struct.Struct("<I")
MAX_FRAME = 1 << 26  # bytes; a longer length prefix means the stream is corrupt


class WireError(Exception):
    """A malformed frame or payload (wrong kind, length or protocol version)."""


class Tick(NamedTuple):
    """One tick's request: ``q, qdot, goal (n,)`` (rad, rad/s) and ``obstacles (M, 5)``."""

    q: np.ndarray
    qdot: np.ndarray
    goal: np.ndarray
    obstacles: np.ndarray


class Action(NamedTuple):
    """One tick's answer: ``qddot (n,)`` (rad/s^2) as returned by ``compute_action``, the
    magnitude before fabrics' cut-off, and the worker's ``compute_action`` wall time (s)."""

    qddot: np.ndarray
    magnitude: float
    seconds: float


def frame(kind: bytes, payload: bytes = b"") -> bytes:
    """The bytes of one frame of ``kind`` (one byte) carrying ``payload``."""
    if len(kind) != 1:
        raise WireError(f"a frame kind is one byte, got {kind!r}")
    return _HEADER.pack(1 + len(payload)) + kind + payload


def read_frame(read_exactly: Callable[[int], bytes]) -> tuple[bytes, bytes]:
    """``(kind, payload)`` of the next frame; ``read_exactly(k)`` returns exactly ``k`` bytes
    (or raises: each side decides what end-of-stream and a timeout mean)."""
    (length,) = _HEADER.unpack(read_exactly(_HEADER.size))
    if not 1 <= length <= MAX_FRAME:
        raise WireError(f"frame length {length} out of range [1, {MAX_FRAME}]")
    body = read_exactly(length)
    return body[:1], body[1:]


def setup_message(
    lengths: list[float],
    points: list[tuple[int, float]],
    n_obstacles: int,
    body_radius: float,
    goal_weight: float,
    planner: dict[str, str] | None = None,
) -> dict[str, Any]:
    """The setup: the arm's link lengths, its collision points ``(link, arc length)``, the fixed
    obstacle count, the points' body radius, the goal weight and fabrics configuration
    overrides (``FabricPlannerConfig`` fields)."""
    return {
        "protocol": PROTOCOL,
        "lengths": [float(v) for v in lengths],
        "points": [[int(k), float(s)] for k, s in points],
        "n_obstacles": int(n_obstacles),
        "body_radius": float(body_radius),
        "goal_weight": float(goal_weight),
        "planner": dict(planner or {}),
    }


def encode_json(doc: dict[str, Any]) -> bytes:
    """A setup or ready payload."""
    return json.dumps(doc, sort_keys=True).encode()


def decode_setup(payload: bytes) -> dict[str, Any]:
    """The setup dict, its protocol version checked."""
    doc = json.loads(payload.decode())
    if doc.get("protocol") != PROTOCOL:
        raise WireError(f"protocol {doc.get('protocol')!r}, this side speaks {PROTOCOL}")
    return dict(doc)


def _floats(payload: bytes, count: int, what: str) -> np.ndarray:
    if len(payload) != 8 * count:
        raise WireError(f"{what}: {len(payload)} bytes, expected {8 * count} ({count} float64)")
    return np.frombuffer(payload, dtype="<f8", count=count)


def encode_tick(q: np.ndarray, qdot: np.ndarray, goal: np.ndarray, obstacles: np.ndarray) -> bytes:
    """A tick payload (see the module docstring); ``obstacles`` is ``(M, 5)``."""
    parts = (q, qdot, goal, np.asarray(obstacles, dtype=float).reshape(-1))
    return np.concatenate(parts).astype("<f8").tobytes()


def decode_tick(payload: bytes, n: int, m: int) -> Tick:
    """A tick payload of an ``n``-joint arm among ``m`` obstacles."""
    v = _floats(payload, 3 * n + OBSTACLE_FIELDS * m, "tick")
    obstacles = v[3 * n :].reshape(m, OBSTACLE_FIELDS)
    return Tick(v[:n], v[n : 2 * n], v[2 * n : 3 * n], obstacles)


def encode_action(qddot: np.ndarray, magnitude: float, seconds: float) -> bytes:
    """An action payload."""
    return np.concatenate((qddot, (magnitude, seconds))).astype("<f8").tobytes()


def decode_action(payload: bytes, n: int) -> Action:
    """An action payload of an ``n``-joint arm."""
    v = _floats(payload, n + 2, "action")
    return Action(v[:n].copy(), float(v[n]), float(v[n + 1]))


def encode_floats(values: np.ndarray) -> bytes:
    """A probe or points payload: float64 values, row-major."""
    return np.asarray(values, dtype="<f8").reshape(-1).tobytes()


def decode_floats(payload: bytes, count: int, what: str) -> np.ndarray:
    """``count`` float64 values of a probe or points payload."""
    return _floats(payload, count, what).copy()
