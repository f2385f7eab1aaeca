"""The campaign on Dask (sim/bench/campaign/dask_executor.py): the same results as serial and
the process pool, a killed worker loses nothing, a worker that always dies gives an error
record that the report counts, a worker with other code is refused, no extra exits 2.

One local cluster (2 worker processes, one thread each) serves the whole module; the CLI runs
reach it through its scheduler's tcp:// address, as on a real cluster.
"""

from __future__ import annotations

import json
import os
import signal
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
from sim.episode import EpisodeConfig

pytest.importorskip("distributed", reason="the cluster extra (pip install -e '.[cluster]')")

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


def test_serial_process_pool_and_dask_give_the_same_results(
    cluster: DaskExecutor, tmp_path_factory: pytest.TempPathFactory
) -> None:
    address = cluster.client.scheduler.address
    assert address.startswith("tcp://127.0.0.1:")
    runs = {
        "serial": ["--executor", "serial"],
        "process": ["--executor", "process", "--workers", "2"],
        "dask": ["--dask", address],
    }
    docs = {k: _campaign(tmp_path_factory.mktemp(k), *v) for k, v in runs.items()}
    assert docs["dask"]["meta"]["executor"] == "dask" and docs["dask"]["meta"]["workers"] == 2
    for doc in docs.values():
        assert len(doc["episodes"]) == 6 and doc["errors"] == []
        for key in ("executor", "workers", "dask"):
            doc["meta"].pop(key, None)
    assert strip_wall(docs["dask"]) == strip_wall(docs["serial"]) == strip_wall(docs["process"])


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
    measured = [replace(j, config=replace(j.config, latency="measured")) for j in jobs[:4]]
    records = run_campaign(measured, cluster)
    assert [r["strategy"] for r in records] == ["elastic"] * 4
    assert not any("error" in r for r in records)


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
