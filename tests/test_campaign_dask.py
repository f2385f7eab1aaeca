"""The campaign on Dask (sim/bench/campaign/dask_executor.py): the same results as serial and
the process pool (under latency "none" and under a fixed charge), a killed worker loses nothing,
a worker that always dies gives an error record that the report counts, a SIGKILLed campaign's
local cluster ends with it and a resume gives the uninterrupted report, Ctrl-C exits 130 and
leaves no process, a worker with other code is refused.

One local cluster (2 worker processes, one thread each) serves the whole module; the CLI runs
reach it through its scheduler's tcp:// address, as on a real cluster. The SIGKILL and Ctrl-C
tests start a campaign with a local cluster of its own, in a subprocess.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import pytest

from elastic.errors import InputError
from sim.bench.__main__ import main
from sim.bench.campaign import (
    Job,
    SerialExecutor,
    build_report,
    markdown,
    run_campaign,
    strip_wall,
)
from sim.bench.campaign.dask_executor import DaskExecutor, parse_address
from sim.bench.campaign.execution import HOLD_ENV
from sim.bench.campaign.store import STORE_NAME
from sim.episode import EpisodeConfig

pytest.importorskip("distributed", reason="the cluster extra (pip install -e '.[cluster]')")

ROOT = Path(__file__).resolve().parent.parent

TINY = [
    "--strategies",
    "elastic,open-loop",
    "--modes",
    "moving",
    "--counts",
    "2",
    "--speeds",
    "1.5",
    "--episodes",
    "3",
    "--duration",
    "3",
    "--no-plots",
    "--latency",
    "none",  # deterministic: the results do not depend on the machine's speed
]


@pytest.fixture(scope="module")
def cluster() -> Iterator[DaskExecutor]:
    with DaskExecutor("local:2") as ex:
        yield ex


@pytest.fixture(scope="module")
def jobs() -> list[Job]:
    configs = [
        EpisodeConfig(mode="moving", n_obstacles=2, speed=1.5, seed=s, duration=3.0, legs=2)
        for s in range(4)
    ]
    return [
        Job(i, s, c)
        for i, (s, c) in enumerate((s, c) for s in ("elastic", "open-loop") for c in configs)
    ]


@pytest.fixture(scope="module")
def serial_records(jobs: list[Job]) -> list[dict]:
    return strip_wall(run_campaign(jobs, SerialExecutor()))


def _campaign(out: Path, *extra: str) -> dict:
    with open(out / "stdout.txt", "w") as stream:
        assert main([*TINY, "--out-dir", str(out), *extra], stream=stream) == 0
    doc = json.loads((out / "bench-campaign.json").read_text())
    return doc


def _comparable(doc: dict) -> dict:
    """The report without its wall-clock keys and where it ran."""
    doc = strip_wall(doc)
    for key in ("executor", "workers", "dask"):
        doc["meta"].pop(key, None)
    return doc


@pytest.fixture(scope="module")
def serial_doc(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """TINY run serially, uninterrupted: the reference report."""
    return _campaign(tmp_path_factory.mktemp("serial"), "--executor", "serial")


def test_serial_process_pool_and_dask_give_the_same_results(
    cluster: DaskExecutor, serial_doc: dict, tmp_path_factory: pytest.TempPathFactory
) -> None:
    address = cluster.client.scheduler.address
    assert address.startswith("tcp://127.0.0.1:")
    runs = {
        "process": ["--executor", "process", "--workers", "2"],
        "dask": ["--dask", address],
    }
    docs = {k: _campaign(tmp_path_factory.mktemp(k), *v) for k, v in runs.items()}
    docs["serial"] = serial_doc
    assert docs["dask"]["meta"]["executor"] == "dask" and docs["dask"]["meta"]["workers"] == 2
    for doc in docs.values():
        assert len(doc["episodes"]) == 6 and doc["errors"] == []
        assert doc["latency"] == "none"
    serial = _comparable(docs["serial"])
    assert _comparable(docs["dask"]) == serial == _comparable(docs["process"])


def test_a_fixed_latency_charge_gives_the_same_results_serially_and_on_dask(
    cluster: DaskExecutor, jobs: list[Job], serial_records: list[dict]
) -> None:
    """A fixed charge per step (20 ms: 2 ticks at 100 Hz) holds the arm the same ticks
    wherever the episode runs; the measured charge would not (the machine's speed)."""
    fixed = [replace(j, config=replace(j.config, latency=0.02)) for j in jobs]
    serial = strip_wall(run_campaign(fixed, SerialExecutor()))
    assert serial != serial_records  # the charge changed the episodes (their "none" runs)
    assert strip_wall(run_campaign(fixed, cluster)) == serial


def test_a_worker_killed_mid_campaign_loses_no_episode(
    cluster: DaskExecutor, jobs: list[Job], serial_records: list[dict]
) -> None:
    client = cluster.client
    killed: list[str] = []
    retried: list[int] = []

    def kill_a_busy_worker(record: dict) -> None:
        if killed:
            return
        busy = [w for w, tasks in client.processing().items() if tasks]
        pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
        os.kill(pid, signal.SIGKILL)
        killed.append(busy[0])

    try:
        records = run_campaign(
            jobs, cluster, kill_a_busy_worker, on_retry=lambda j, e: retried.append(j.index)
        )
    finally:
        client.wait_for_workers(2, timeout=120)
    assert killed and retried  # a worker died with episodes in flight, and they ran again
    assert not any("error" in r for r in records)
    assert strip_wall(records) == serial_records


def kill_own_worker(job: Job) -> dict:
    """A test double for run_job: the worker process running it dies (SIGKILL), every time."""
    os.kill(os.getpid(), signal.SIGKILL)
    raise AssertionError("unreachable")


def test_an_episode_whose_worker_always_dies_is_retried_once_then_counted_as_an_error(
    cluster: DaskExecutor, jobs: list[Job]
) -> None:
    retried: list[int] = []
    try:
        records = run_campaign(
            jobs[:1], cluster, run=kill_own_worker, on_retry=lambda j, e: retried.append(j.index)
        )
    finally:
        cluster.client.wait_for_workers(2, timeout=120)
    assert retried == [0]
    (err,) = records
    assert err["attempts"] == 2 and err["error"].startswith("KilledWorker")
    assert (err["strategy"], err["seed"]) == ("elastic", 0)
    grid = {"modes": ["moving"], "counts": [2], "speeds": [1.5], "episodes": 1, "seed": 0}
    settings = {"duration": 3.0, "rate": 100.0, "control_intervals": {}, "latency": "none"}
    where = {"infeasible": {}, "skipped": {}, "workers": 2, "executor": "dask"}
    meta = grid | settings | where
    report = build_report(records, ["elastic"], meta, 1.0)
    assert report["strategies"]["elastic"]["errors"] == 1
    assert report["strategies"]["elastic"]["episodes"] == 0  # no metric counts it
    assert report["errors"] == records
    assert "Errors: 1 episode(s) have no result" in markdown(report)


def test_measured_latency_runs_on_the_workers_also_once_restarted(
    cluster: DaskExecutor, jobs: list[Job]
) -> None:
    """Under measured latency the elastic controller plans in a process of its own: the local
    cluster's workers, those restarted by the tests above included, may start one."""
    cluster.client.wait_for_workers(2, timeout=120)
    measured = [replace(j, config=replace(j.config, latency="measured")) for j in jobs[:2]]
    records = run_campaign(measured, cluster)
    assert [r["strategy"] for r in records] == ["elastic"] * 2
    assert not any("error" in r for r in records)


def _group(pgid: int) -> list[int]:
    """Pids of the live processes in process group ``pgid``."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if os.getpgid(int(entry.name)) == pgid:
                    pids.append(int(entry.name))
            except ProcessLookupError:
                pass
    return pids


def _stored(out: Path) -> int:
    path = out / STORE_NAME
    return max(0, len(path.read_bytes().split(b"\n")) - 2) if path.exists() else 0


def _start_on_a_local_cluster(out: Path, *extra: str, hold: int) -> subprocess.Popen:
    """``python -m sim.bench TINY --dask local:2`` in a process group of its own, SIGINT at its
    default (a child of a background job would inherit it ignored), holding still once ``hold``
    episodes are stored (``HOLD_ENV``: the signal then lands mid-campaign however starved this
    process is)."""
    cmd = [sys.executable, "-m", "sim.bench", *TINY, *extra, "--dask", "local:2"]
    return subprocess.Popen(
        [*cmd, "--out-dir", str(out)],
        cwd=ROOT,
        env={**os.environ, HOLD_ENV: str(hold)},
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


HANG_GUARD = 600.0
"""Seconds a test waits for the campaign before it calls it hung (imports, the cluster and the
first kernel compilation come first: minutes on a loaded machine)."""


def _gone(pgid: int, timeout: float = 30.0) -> list[int]:
    """The processes of group ``pgid`` still alive after up to ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while _group(pgid) and time.monotonic() < deadline:
        time.sleep(0.2)
    return _group(pgid)


def test_sigkill_of_a_campaign_on_a_local_cluster_then_resume_gives_the_same_results(
    cluster: DaskExecutor, serial_doc: dict, tmp_path: Path
) -> None:
    """SIGKILL the campaign (not its workers) once 2 episodes are stored: its cluster's workers
    end with it, the stored episodes are the uninterrupted run's, and a resume (here on another
    cluster) runs the rest and gives the uninterrupted run's report."""
    proc = _start_on_a_local_cluster(tmp_path, hold=2)
    try:
        deadline = time.monotonic() + HANG_GUARD
        while _stored(tmp_path) < 2 and proc.poll() is None:
            if time.monotonic() > deadline:  # a hang: never signal before then
                pytest.fail(f"fewer than 2 episodes stored in {HANG_GUARD:g} s")
            time.sleep(0.01)
        assert len(_group(proc.pid)) >= 3, proc.stderr  # the campaign and its 2 workers
        os.kill(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=HANG_GUARD)
    finally:
        proc.kill()
    assert _gone(proc.pid) == []  # the workers did not outlive the campaign
    kept = _stored(tmp_path)
    assert 2 <= kept < 6
    assert not (tmp_path / "bench-campaign.json").exists()
    address = cluster.client.scheduler.address
    assert _comparable(_campaign(tmp_path, "--dask", address, "--resume")) == _comparable(
        serial_doc
    )
    assert _stored(tmp_path) == 6  # only the missing episodes ran


def test_ctrl_c_of_a_campaign_on_a_local_cluster_exits_130_and_leaves_no_process(
    tmp_path: Path,
) -> None:
    """A terminal's Ctrl-C (SIGINT to the process group) under measured latency: the workers
    ignore it and the campaign stops them; their elastic controllers' planner processes end
    too."""
    proc = _start_on_a_local_cluster(
        tmp_path, "--strategies", "elastic", "--latency", "measured", hold=1
    )
    try:
        deadline = time.monotonic() + HANG_GUARD
        while _stored(tmp_path) < 1 and proc.poll() is None:
            if time.monotonic() > deadline:  # a hang: never signal before then
                pytest.fail(f"fewer than 1 episodes stored in {HANG_GUARD:g} s")
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=HANG_GUARD)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted, no report written" in err.splitlines()[-1]
    assert _gone(proc.pid) == []


def test_a_worker_with_other_code_is_refused(
    cluster: DaskExecutor,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import sim.bench.campaign.dask_executor as dask_executor

    monkeypatch.setattr(dask_executor, "code_version", lambda: "0" * 64)  # this process only
    with pytest.raises(SystemExit) as exc:
        main([*TINY, "--out-dir", str(tmp_path), "--dask", cluster.client.scheduler.address])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "runs other code" in err and "same version of elastic-strips" in err


def test_daemonic_workers_are_refused_saying_how_to_start_them() -> None:
    """Dask's default (``dask worker`` without DASK_DISTRIBUTED__WORKER__DAEMON=False): its
    worker processes could not start the elastic controller's planner process."""
    import dask.config
    import distributed

    from sim.bench.campaign.dask_executor import NON_DAEMON_HINT, DaemonicWorkerError

    # Dask's default, set here because the module's cluster unsets it while it lives.
    with (
        dask.config.set({"distributed.worker.daemon": True}),
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
        ) as daemonic,
    ):
        with pytest.raises(DaemonicWorkerError, match="is a daemonic process") as exc:
            DaskExecutor(daemonic.scheduler_address)
    assert NON_DAEMON_HINT in str(exc.value)


def test_parse_address() -> None:
    assert parse_address("local:3") == ("local", 3)
    assert parse_address("local", workers=5) == ("local", 5)
    assert parse_address("local:2", workers=2) == ("local", 2)
    assert parse_address("tcp://10.0.0.1:8786") == ("tcp://10.0.0.1:8786", None)
    for bad in ("local:0", "local:x", "localhost", "tcp://", "8786"):
        with pytest.raises(InputError):
            parse_address(bad)
    with pytest.raises(InputError, match="disagree"):
        parse_address("local:2", workers=3)


def test_a_task_checks_its_workers_code_version() -> None:
    from sim.bench.campaign.dask_executor import CodeMismatchError, run_checked
    from sim.bench.campaign.fingerprint import code_version

    assert run_checked(code_version(), divmod, 7, 2) == (3, 1)
    with pytest.raises(CodeMismatchError, match="runs other code"):
        run_checked("0" * 64, divmod, 7, 2)
