"""python -m sim.bench.scaling (sim/bench/scaling.py): the fixed campaign, ready workers on
both executors, the paired ratios and the target from known times, and one tiny real run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim.bench.scaling import (
    OVERHEAD_TARGET,
    fixed_jobs,
    main,
    ready_executor,
    report,
    summarise,
)

pytest.importorskip("distributed", reason="the cluster extra (pip install -e '.[cluster]')")


def test_the_fixed_campaign_is_every_strategy_on_every_cell() -> None:
    jobs = fixed_jobs(["elastic", "open-loop"], episodes=3, duration=2.0)
    assert [j.index for j in jobs] == list(range(2 * 2 * 2 * 2 * 3))
    cells = {(j.strategy, j.config.mode, j.config.n_obstacles, j.config.speed) for j in jobs}
    assert len(cells) == 16 and all(j.config.strategy == j.strategy for j in jobs)
    assert {j.config.latency for j in jobs} == {"none"} and {j.config.duration for j in jobs} == {
        2.0
    }


def _run(campaign: float, cpu: float = 8.0) -> dict:
    return {"start": 1.0, "campaign": campaign, "stop": 0.5, "total": campaign + 1.5, "cpu": cpu}


def test_overhead_and_speed_up_are_medians_of_paired_ratios() -> None:
    """Known times: per repeat Dask / pool = 1.03 and 1.075 (median 1.0525), the pool's
    1 -> 2 speed-ups 2.0 and 2.0, Dask's 10.3 / 5.1 and 12.9 / 6.0."""
    runs = {
        "process:1": [_run(10.0), _run(12.0)],
        "dask:1": [_run(10.3, cpu=8.4), _run(12.9, cpu=8.0)],
        "process:2": [_run(5.0), _run(6.0)],
        "dask:2": [_run(5.1), _run(6.0)],
    }
    s = summarise({"runs": runs, "identical": True}, n_jobs=10, workers=[1, 2])
    assert s["overhead"][1] == pytest.approx(0.0525)
    assert s["overhead"][2] == pytest.approx((1.02 + 1.0) / 2 - 1)
    assert s["speedup"]["process"] == pytest.approx(2.0)
    assert s["speedup"]["dask"] == pytest.approx((10.3 / 5.1 + 12.9 / 6.0) / 2)
    assert s["cells"]["dask:1"]["ms_per_episode"] == pytest.approx(1e3 * 11.6 / 10)
    assert s["cells"]["process:2"]["total"] == pytest.approx(7.0)
    assert s["cpu_overhead"][1] == pytest.approx(0.025) and s["cpu_overhead"][2] == 0.0
    assert s["cells"]["dask:1"]["cpu_ms_per_episode"] == pytest.approx(1e3 * 8.2 / 10)
    assert not s["target"]["holds"] and OVERHEAD_TARGET == 0.05  # 5.25% > 5%
    runs["dask:1"] = [_run(10.4), _run(12.0)]  # 1.04 and 1.0: median 1.02
    assert summarise({"runs": runs, "identical": True}, 10, [1, 2])["target"]["holds"]


def _warmed_in(_: int) -> tuple[int, bool]:
    import os

    from elastic.planners import grid_astar

    return os.getpid(), grid_astar._WARM.is_set()


def test_every_worker_of_a_ready_process_pool_has_warmed_up(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The workers (forked from this process, where the flag is cleared) loaded the kernels."""
    import os
    import threading

    from elastic import jit
    from elastic.planners import grid_astar

    if not jit.compiled():
        pytest.skip("the numpy path: no compiled kernels to load")
    monkeypatch.setattr(grid_astar, "_WARM", threading.Event())  # as in a fresh process
    with ready_executor("process", 2) as pool:
        answers = set(pool.map(_warmed_in, range(8)))
    assert all(warm for _, warm in answers)
    assert os.getpid() not in {pid for pid, _ in answers}


def test_a_tiny_run_reports_both_executors_with_identical_records(tmp_path: Path) -> None:
    argv = ["--repeats", "1", "--episodes", "1", "--duration", "0.3", "--strategies"]
    assert main([*argv, "open-loop", "--workers", "1", "--out-dir", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "bench-scaling.json").read_text())
    assert doc["identical"] is True and doc["episodes"] == 8
    assert set(doc["summary"]["cells"]) == {"process:1", "dask:1"}
    for runs in doc["runs"].values():
        (run,) = runs
        assert run["total"] == pytest.approx(run["start"] + run["campaign"] + run["stop"])
        assert 0 < run["cpu"]
    text = (tmp_path / "bench-scaling.md").read_text()
    assert text == report(doc) and "| Dask LocalCluster | 1 |" in text
