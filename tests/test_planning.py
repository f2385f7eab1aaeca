"""Plan requests served beside the loop (elastic.control.planning, elastic.control.plan_worker):
the release rule,
catching up, cancellation, errors, and workers that stop when closed."""

from __future__ import annotations

import multiprocessing
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from elastic.control.plan_worker import ProcessWorker, ThreadWorker
from elastic.control.planning import (
    AsyncPlanning,
    PlanOutcome,
    PlanRequest,
    StripFactory,
    SyncPlanning,
)
from elastic.errors import PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.params import StripParams
from elastic.planners.trajectory import Trajectory

ARM = PlanarArm((10.0, 7.0))
PARK = np.array([np.pi / 2, np.pi / 4])
GOAL = np.array([3 * np.pi / 4, np.pi / 2])
EMPTY = Scene([])
WORKERS = {"thread": ThreadWorker, "process": ProcessWorker}
STRIP = StripFactory(StripParams(), 1.0)  # the strips a replanner at 1 rad/s builds
PATIENCE = 300.0
"""Seconds a test waits for a plan before it calls it lost: a guard against a hang only. The
first strip built in a process may compile the kernels (over 30 s on a loaded machine with a
cold cache)."""


def plan_workers() -> list:
    """The live plan-worker threads and processes of this process."""
    threads = [t for t in threading.enumerate() if t.name == "plan-worker" and t.is_alive()]
    return threads + [p for p in multiprocessing.active_children() if p.name == "plan-worker"]


def wait_for(path: Path, timeout: float = PATIENCE) -> None:
    """Block until the marker file ``path`` exists (made by a test double, perhaps in a worker
    process); ``timeout`` only guards against a hang, no test relies on its length."""
    end = time.monotonic() + timeout
    while not path.exists():
        assert time.monotonic() < end, f"{path.name} never appeared"
        time.sleep(0.001)


class LoggedLine:
    """A planner test double: creates the file ``started`` (if given) when a plan starts, waits
    until the test creates the file ``go`` (if given: the plan runs until the test lets it end),
    sleeps ``seconds`` (wall clock), appends the start's first joint to ``log``, returns the line
    start -> goal. Files, so that it works from a worker process too."""

    def __init__(self, log: Path, seconds: float = 0.0, started: Path | None = None,
                 go: Path | None = None) -> None:  # fmt: skip
        self.log, self.seconds, self.started, self.go = log, seconds, started, go

    def plan(self, start, goal, scene):
        if self.started is not None:
            self.started.touch()
        if self.go is not None:
            wait_for(self.go)
        time.sleep(self.seconds)
        with open(self.log, "a") as f:
            f.write(f"{start[0]:.6f}\n")
        return Trajectory(np.stack((start, goal))).resample(np.radians(5.0))


class Broken:
    """A planner test double with a bug: it raises something other than PlanningError."""

    def plan(self, start, goal, scene):
        raise ZeroDivisionError("a bug in the planner")


def request(i: int, role: str = "planner", sim_time: float = 0.0, wall_time: float = 0.0,
            start=PARK) -> PlanRequest:  # fmt: skip
    return PlanRequest(i, role, np.asarray(start, float), GOAL, EMPTY, sim_time, wall_time)


class FakeWorker:
    """A worker test double: outcomes are set by the test, waits are recorded, nothing runs."""

    def __init__(self) -> None:
        self.outcomes: dict[int, PlanOutcome] = {}
        self.waits: list[tuple[int, float]] = []
        self.submitted: list[int] = []
        self.closed = False

    def submit(self, req: PlanRequest) -> None:
        self.submitted.append(req.id)

    def outcome(self, request_id: int) -> PlanOutcome | None:
        return self.outcomes.get(request_id)

    def wait(self, request_id: int, timeout: float) -> bool:
        self.waits.append((request_id, timeout))
        return request_id in self.outcomes

    def close(self) -> None:
        self.closed = True


def done(i: int, finished: float) -> PlanOutcome:
    return PlanOutcome(i, Trajectory(np.stack((PARK, GOAL))), None, 0.1, finished)


def test_a_plan_is_usable_no_earlier_than_its_latency_after_the_request():
    """Requested at t_r = 1.0 s (snapshot time) and wall time 50.0; done at wall 50.3: usable
    from the first snapshot at t_r + 0.3, never before, even once it is done."""
    worker = FakeWorker()
    planning = AsyncPlanning(worker)
    planning.submit(request(1, sim_time=1.0, wall_time=50.0))
    assert planning.poll(1.5) is None  # not done yet: not usable, whatever the time
    worker.outcomes[1] = done(1, 50.3)
    assert planning.poll(1.0) is None and planning.poll(1.29) is None
    got = planning.poll(1.3)
    assert got is not None and got[0].id == 1 and got[1].id == 1
    assert planning.pending is None and planning.poll(9.0) is None  # handed over once


def test_a_newer_request_makes_the_outcome_of_an_outdated_one_unusable():
    worker = FakeWorker()
    planning = AsyncPlanning(worker)
    planning.submit(request(1))
    planning.submit(request(2))
    worker.outcomes[1] = done(1, 0.0)
    assert planning.poll(10.0) is None  # the outcome of request 1 answers nothing now
    worker.outcomes[2] = done(2, 0.0)
    assert planning.poll(10.0)[0].id == 2


def test_catch_up_waits_no_longer_than_the_wall_clock_needs_to_catch_up():
    """Requested 0.01 s of wall time ago at snapshot time 0; the loop is now at simulated time
    0.05: the wait is for the plan, at most the 0.04 s the wall clock is behind. The wall clock
    is a fake that stands at 50.0 s (the real one moves on while the test runs, by more than
    0.04 s on a loaded machine)."""
    worker, wall = FakeWorker(), 50.0
    planning = AsyncPlanning(worker, clock=lambda: wall)
    planning.submit(request(1, sim_time=0.0, wall_time=wall - 0.01))
    planning.catch_up(0.05)
    ((rid, timeout),) = worker.waits
    assert rid == 1 and 0.0 < timeout <= 0.04 and timeout == pytest.approx(0.04)
    planning.catch_up(-1.0)  # simulated time behind the wall clock: no wait at all
    assert len(worker.waits) == 1
    planning.close()
    assert worker.closed and planning.catch_up(1.0) == 0.0 and len(worker.waits) == 1


def test_sync_planning_plans_in_submit_and_hands_over_at_once(tmp_path):
    planning = SyncPlanning({"planner": LoggedLine(tmp_path / "log")}, ARM)
    planning.submit(request(7, sim_time=3.0))
    assert (tmp_path / "log").read_text() == f"{PARK[0]:.6f}\n"  # planned already
    req, out = planning.poll(-1.0)  # usable at once, whatever the time
    assert req.id == out.id == 7 and out.trajectory is not None and out.strip is None
    assert planning.poll(99.0) is None and planning.catch_up(99.0) == 0.0


@pytest.mark.parametrize("kind", WORKERS)
def test_a_newer_request_replaces_one_that_has_not_started(kind, tmp_path):
    """While request 1 runs, 2 then 3 arrive: 2 is never planned, 3 is planned next. Request 1
    runs from its ``started`` marker until the test creates ``go``."""
    log, started, go = tmp_path / "log", tmp_path / "started", tmp_path / "go"
    planner = LoggedLine(log, started=started, go=go)
    worker = WORKERS[kind]({"planner": planner}, ARM, STRIP)
    try:
        worker.submit(request(1, start=PARK))
        wait_for(started)  # request 1 is being planned
        worker.submit(request(2, start=PARK + 0.1))
        worker.submit(request(3, start=PARK + 0.2))
        go.touch()
        assert worker.wait(3, PATIENCE)
        assert worker.outcome(1) is None and worker.outcome(2) is None  # answered by the newest
        assert log.read_text().split() == [f"{PARK[0]:.6f}", f"{PARK[0] + 0.2:.6f}"]
    finally:
        worker.close()


@pytest.mark.parametrize("kind", WORKERS)
def test_the_worker_builds_the_strip_where_the_plan_was_made(kind, tmp_path):
    worker = WORKERS[kind]({"planner": LoggedLine(tmp_path / "log")}, ARM, STRIP)
    try:
        req = PlanRequest(1, "planner", PARK, GOAL, EMPTY, 0.0, time.perf_counter(), check=True)
        worker.submit(req)
        assert worker.wait(1, PATIENCE)
        out = worker.outcome(1)
        assert out.trajectory is not None and out.strip is not None and out.error is None
        assert np.array_equal(out.strip.configs[0], PARK) and out.strip.status.ok
        assert out.finished >= req.wall_time + out.seconds  # one clock for both processes
    finally:
        worker.close()


@pytest.mark.parametrize("kind", WORKERS)
def test_a_plan_broken_where_it_was_made_is_a_failure_not_a_stale_plan(kind, tmp_path):
    """The line PARK -> GOAL through a disc: the planner double returns it anyway; the strip
    built on it against the same scene is broken, so the outcome is a failure with the reason."""
    mid = ARM.fk(0.5 * (PARK + GOAL))[1:].mean(axis=0)
    scene = Scene([Circle(mid, 1.5)])
    worker = WORKERS[kind]({"planner": LoggedLine(tmp_path / "log")}, ARM, STRIP)
    try:
        worker.submit(PlanRequest(1, "planner", PARK, GOAL, scene, 0.0, 0.0, check=True))
        assert worker.wait(1, PATIENCE)
        out = worker.outcome(1)
        assert out.trajectory is None and out.strip is None
        assert "the strip built on the new plan is broken" in out.reason
    finally:
        worker.close()


@pytest.mark.parametrize("kind", WORKERS)
def test_a_planning_error_is_a_reason_and_a_bug_is_an_error(kind):
    class Fails:
        def plan(self, start, goal, scene):
            raise PlanningError("no way through")

    worker = WORKERS[kind]({"planner": Fails(), "fallback": Broken()}, ARM, STRIP)
    try:
        worker.submit(request(1))
        assert worker.wait(1, PATIENCE)
        out = worker.outcome(1)
        assert out.reason == "no way through" and out.error is None and out.trajectory is None
        worker.submit(request(2, role="fallback"))
        assert worker.wait(2, PATIENCE)
        assert isinstance(worker.outcome(2).error, ZeroDivisionError)
    finally:
        worker.close()


@pytest.mark.parametrize("kind", WORKERS)
def test_nothing_is_left_running_after_close_even_mid_plan(kind, tmp_path):
    """The process's plan never ends by itself (it waits for a ``go`` that never comes): close
    terminates it mid-plan. The thread's takes 0.3 s: close waits for it."""
    before, started = plan_workers(), tmp_path / "started"
    go = tmp_path / "go" if kind == "process" else None
    planner = LoggedLine(tmp_path / "log", 0.3 if go is None else 0.0, started=started, go=go)
    worker = WORKERS[kind]({"planner": planner}, ARM, STRIP)
    assert len(plan_workers()) == len(before) + 1 and worker.alive
    worker.submit(request(1))
    wait_for(started)  # mid-plan
    worker.close()
    assert not worker.alive and plan_workers() == before
    worker.close()  # idempotent


def test_the_planner_process_ends_when_its_parent_is_killed(tmp_path):
    """kill -9 of the process that owns a ProcessWorker (no close, no atexit): the worker reads
    the end of its pipe and exits instead of living on as an orphan."""
    import os
    import signal
    import subprocess
    import sys

    script = (
        "import time, numpy as np\n"
        "from elastic.geometry.arm import PlanarArm\n"
        "from elastic.control.planning import StripFactory\n"
        "from elastic.params import StripParams\n"
        "from elastic.control.plan_worker import ProcessWorker\n"
        "w = ProcessWorker({}, PlanarArm((10.0, 7.0)), StripFactory(StripParams(), 1.0))\n"
        "print(w._process.pid, flush=True)\n"
        "time.sleep(600)\n"
    )
    root = Path(__file__).resolve().parents[1]
    parent = subprocess.Popen([sys.executable, "-c", script], cwd=root, stdout=subprocess.PIPE,
                              text=True)  # fmt: skip
    try:
        child = int(parent.stdout.readline())
        assert alive(child)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(timeout=30)
        deadline = time.monotonic() + 30
        while alive(child) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not alive(child)
    finally:
        parent.kill()


def alive(pid: int) -> bool:
    """The process exists and is not a zombie."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"
