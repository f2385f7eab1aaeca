"""The fabrics worker: a process in the fabrics venv that answers one request per control tick.

Run as ``<fabrics venv>/bin/python -I fabrics_worker.py`` by
:class:`~sim.bench.strategies.fabrics_client.FabricsWorker`; it speaks
:mod:`~sim.bench.strategies.fabrics_wire` on its standard input and output. It imports only the
standard library, numpy and (in :func:`main`) the planner adapter
:mod:`~sim.bench.strategies.fabrics_planner`, never the project: the fabrics venv has numpy < 2
and no project installed.

:func:`serve` is the loop, whatever the planner: a test double (``tests/fabrics_double.py``)
runs the same loop with a planner that is not fabrics. The worker ends when asked (``Q``), when
its input closes (the controller is gone: a worker never outlives its controller's process), or
after reporting an error (``E``, a traceback) with exit status 1.
"""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Callable
from typing import Any, BinaryIO, Protocol

import numpy as np

if __package__:
    from . import fabrics_wire as wire
else:  # run as a script (``python -I`` leaves the script's directory off the path)
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import fabrics_wire as wire  # type: ignore[no-redef]


class Planner(Protocol):
    """What :func:`serve` drives: the fabrics adapter, or a test double."""

    info: dict[str, Any]
    n: int
    m: int
    n_points: int

    def action(self, tick: wire.Tick) -> wire.Action:
        """The planner's answer to one tick."""
        ...

    def points(self, q: np.ndarray) -> np.ndarray:
        """``(n_points, 2)`` the collision points at ``q`` as the planner computes them."""
        ...


class EndOfInput(Exception):
    """The controller closed the worker's input."""


def reader(stream: BinaryIO) -> Callable[[int], bytes]:
    """``read_exactly(k)`` on a binary stream; :class:`EndOfInput` at its end."""

    def read_exactly(k: int) -> bytes:
        chunks, got = [], 0
        while got < k:
            chunk = stream.read(k - got)
            if not chunk:
                raise EndOfInput
            chunks.append(chunk)
            got += len(chunk)
        return b"".join(chunks)

    return read_exactly


def _answer(planner: Planner, kind: bytes, payload: bytes) -> bytes:
    """The frame answering one request (``T`` or ``K``)."""
    if kind == wire.TICK:
        action = planner.action(wire.decode_tick(payload, planner.n, planner.m))
        return wire.frame(wire.ACTION, wire.encode_action(*action))
    if kind == wire.PROBE:
        q = wire.decode_floats(payload, planner.n, "probe")
        return wire.frame(wire.POINTS, wire.encode_floats(planner.points(q)))
    raise wire.WireError(f"unknown request kind {kind!r}")


def serve(
    build: Callable[[dict[str, Any]], Planner],
    read_exactly: Callable[[int], bytes],
    write: Callable[[bytes], Any],
) -> int:
    """Answer requests until ``Q`` or the end of input (0); after an error, report it (1).

    The first request must be the setup ``S``; ``build(setup)`` makes the planner and the
    answer ``R`` carries its ``info``.
    """
    try:
        kind, payload = wire.read_frame(read_exactly)
        if kind != wire.SETUP:
            raise wire.WireError(f"the first request must be a setup, got {kind!r}")
        planner = build(wire.decode_setup(payload))
        write(wire.frame(wire.READY, wire.encode_json(planner.info)))
        while True:
            kind, payload = wire.read_frame(read_exactly)
            if kind == wire.QUIT:
                return 0
            write(_answer(planner, kind, payload))
    except EndOfInput:
        return 0
    except Exception:
        try:
            write(wire.frame(wire.ERROR, traceback.format_exc().encode()))
        except OSError:
            pass  # the controller is gone
        return 1


def protocol_streams() -> tuple[BinaryIO, BinaryIO]:
    """Unbuffered copies of standard input and output for the protocol; afterwards file
    descriptor 1 and ``sys.stdout`` are standard error, so a stray ``print`` (fabrics prints
    while it builds) cannot corrupt the protocol."""
    proto_in = os.fdopen(os.dup(0), "rb", buffering=0)
    proto_out = os.fdopen(os.dup(1), "wb", buffering=0)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    return proto_in, proto_out


def main() -> int:
    """The worker in the fabrics venv."""
    import logging

    # compute_action logs a warning for every action it zeroes: the action's magnitude travels
    # in the protocol instead, and the log would grow by a line per tick.
    logging.getLogger().setLevel(logging.ERROR)
    proto_in, proto_out = protocol_streams()
    import fabrics_planner

    return serve(fabrics_planner.FabricsPlanner, reader(proto_in), proto_out.write)


if __name__ == "__main__":
    raise SystemExit(main())
