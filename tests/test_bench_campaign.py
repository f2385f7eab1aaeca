"""The campaign benchmark (``python -m sim.bench``): a tiny campaign's JSON (its rows recompute
its summary), executor independence, bad usage, reason classes."""

from __future__ import annotations

import json
import math
import statistics
from pathlib import Path

import pytest

from sim.bench.__main__ import main
from sim.bench.campaign import LEGS, reason_class, strip_wall
from sim.bench.campaign.schema import EPISODE_KEYS, ORACLE_KEYS, STRATEGY_KEYS, problems
from sim.bench.campaign.stats import Z95

TINY = [
    "--strategies",
    "elastic,open-loop,mppi",
    "--modes",
    "moving",
    "--counts",
    "2",
    "--speeds",
    "1.5",
    "--episodes",
    "3",
    "--duration",
    "4",
    "--latency",
    "none",
    "--no-plots",
]


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, dict]:
    out = tmp_path_factory.mktemp("bench")
    docs = []
    for kind, extra in (("serial", []), ("process", ["--workers", "2"])):
        path = out / f"{kind}.json"
        argv = [*TINY, "--executor", kind, *extra, "--out-dir", str(out), "--json", str(path)]
        with open(out / f"{kind}.txt", "w") as stream:
            assert main(argv, stream=stream) == 0
        docs.append(json.loads(path.read_text()))
        assert docs[-1]["wall_clock"]["command"] == " ".join(["python -m sim.bench", *argv])
    md = (out / "bench-campaign.md").read_text()  # the last run's, on the process pool
    assert md.startswith("# Campaign benchmark")
    assert f"Command: `python -m sim.bench {' '.join(argv)}`" in md
    return docs[0], docs[1]


def _wilson(k: int, n: int) -> list[float]:
    """The Wilson interval written out again (Wilson 1927), to recompute the summary's."""
    c = (k + Z95**2 / 2) / (n + Z95**2)
    h = Z95 / (n + Z95**2) * math.sqrt(k * (n - k) / n + Z95**2 / 4)
    return [0.0 if k == 0 else c - h, 1.0 if k == n else c + h]


def _mcnemar(b: int, c: int) -> float:
    m = b + c
    return min(1.0, 2 * sum(math.comb(m, i) for i in range(min(b, c) + 1)) / 2**m)


def test_tiny_campaign_json_follows_the_schema(campaigns: tuple[dict, dict]) -> None:
    doc = campaigns[0]
    assert problems(doc) == []
    assert doc["latency"] == "none"
    assert set(doc["strategies"]) == {"elastic", "open-loop", "mppi"}
    for name, m in doc["strategies"].items():
        assert [k for k in STRATEGY_KEYS if k not in m] == [], name
        assert m["episodes"] == 3
        assert m["tick_ms_p50"] <= m["tick_ms_p99"] <= m["tick_ms_p999"] <= m["tick_ms_max"]
        assert m["success_vs_oracle"] is None  # until the oracle fills it
    assert doc["meta"]["episode_config"]["latency"] == "none"
    for row in doc["episodes"]:
        assert list(row)[: len(EPISODE_KEYS)] == list(EPISODE_KEYS)
        assert all(row[k] is None for k in ORACLE_KEYS)  # until the oracle fills them
        assert "tick_ms" not in row and "tick_ms_all" not in row
        assert row["success"] == (row["goals_reached"] >= LEGS and row["contacts"] == 0)
        arrived = len(row["leg_times"]) >= LEGS
        assert row["time_to_goal"] == (pytest.approx(sum(row["leg_times"])) if arrived else None)
    assert {(r["strategy"], r["mode"], r["count"], r["speed"]) for r in doc["rows"]} == {
        (s, "moving", 2, 1.5) for s in ("elastic", "open-loop", "mppi")
    }


def test_tiny_campaign_rows_recompute_its_summary(campaigns: tuple[dict, dict]) -> None:
    """Every rate, interval, paired table and p-value recomputed from the episode rows alone."""
    doc = campaigns[0]
    eps = doc["episodes"]
    by = {s: {(e["mode"], e["count"], e["speed"], e["seed"]): e for e in eps if e["strategy"] == s}
          for s in doc["strategies"]}  # fmt: skip
    for name, m in doc["strategies"].items():
        ok = [e["success"] for e in by[name].values()]
        assert sorted(k[3] for k in by[name]) == [0, 1, 2]
        assert m["success_rate"] == pytest.approx(sum(ok) / len(ok))
        assert m["success_ci"] == pytest.approx(_wilson(sum(ok), len(ok)))
        assert m["contacts"] == sum(e["contacts"] for e in by[name].values())
        times = [e["time_to_goal"] for e in by[name].values() if e["success"]]
        assert m["time_to_goal"] == (pytest.approx(statistics.median(times)) if times else None)
    for other, t in doc["paired"].items():
        ours, theirs = by["elastic"], by[other]
        b = sum(1 for k in ours if ours[k]["success"] and not theirs[k]["success"])
        c = sum(1 for k in ours if theirs[k]["success"] and not ours[k]["success"])
        assert (t["all"]["first_only"], t["all"]["second_only"]) == (b, c)
        assert t["all"]["p"] == pytest.approx(_mcnemar(b, c))
        assert t["all"]["pairs"] == 3 and [c["p"] for c in t["cells"]] == [t["all"]["p"]]
    assert set(doc["paired"]) == {"open-loop", "mppi"}
    (cell,) = doc["cells"]
    wins = {s: sum(e["success"] for e in by[s].values()) for s in doc["strategies"]}
    assert wins[cell["leader"]] == max(wins.values())
    # Three seeds cannot make any strategy significantly best (p >= 2 / 2^3).
    assert cell["best"] is None and cell["leader"] in cell["tie"]
    assert [t["name"] for t in doc["targets"]]


def test_serial_and_process_executors_give_the_same_results(
    campaigns: tuple[dict, dict],
) -> None:
    serial, parallel = campaigns
    assert serial["meta"]["executor"] == "serial" and parallel["meta"]["executor"] == "process"
    for doc in (serial, parallel):
        doc["meta"].pop("executor")
        doc["meta"].pop("workers")
    assert strip_wall(serial) == strip_wall(parallel)
    assert "wall_clock" not in strip_wall(serial)


def test_bad_usage_exits_2(tmp_path: Path) -> None:
    for argv in (["--strategies", "nope"], ["--latency", "soon"], ["--latency", "-0.1"]):
        with pytest.raises(SystemExit) as exc:
            main([*argv, "--out-dir", str(tmp_path)])
        assert exc.value.code == 2


def test_the_campaign_charges_measured_latency_by_default_and_says_so(tmp_path: Path) -> None:
    """The default latency is "measured": the JSON and the Markdown say which model ran, and the
    tick budget is reported from every tick of elastic."""
    from sim.bench.__main__ import build_parser

    assert build_parser().parse_args([]).latency == "measured"
    argv = [*TINY[: TINY.index("--latency")], "--episodes", "1", "--no-plots"]
    argv += ["--executor", "serial", "--out-dir", str(tmp_path), "--strategies", "elastic"]
    with open(tmp_path / "out.txt", "w") as stream:
        assert main(argv, stream=stream) == 0
    doc = json.loads((tmp_path / "bench-campaign.json").read_text())
    assert doc["latency"] == "measured"
    assert "Latency: measured" in (tmp_path / "bench-campaign.md").read_text()
    budget = [t for t in doc["wall_targets"] if "p99.9" in t["name"]]
    assert len(budget) == 1 and budget[0]["holds"] in (True, False)


def test_reason_class_elides_configurations_and_decimals_only() -> None:
    a = "goal configuration [2.356194490, 1.57] is in collision: clearance -0.4057 <= margin 0"
    b = "goal configuration [1.5, 0.78] is in collision: clearance -1.2e-05 <= margin 0"
    assert reason_class(a) == reason_class(b)
    assert reason_class(a).startswith("goal configuration [...] is in collision: clearance x")
    grid = "no path at resolution 5 deg (72x72 grid, margin 0)"
    assert reason_class(grid) == grid  # integers are part of the reason


def test_resolution_line_counts_best_cells_and_the_episodes_ties_need() -> None:
    from sim.bench.campaign.document import resolution_line

    cells = [
        {"best": "a", "rival": "b", "episodes_needed": 9},
        {"best": None, "rival": "b", "episodes_needed": 40},
        {"best": None, "rival": "c", "episodes_needed": 20},
        {"best": None, "rival": "b", "episodes_needed": None},
        {"best": None, "rival": None, "episodes_needed": None},  # one strategy: not contested
    ]
    assert resolution_line(cells, 12) == (
        "A best strategy in 1 of 4 cells at 12 episodes per cell; 2 of the ties show a "
        "difference, which would take a median of 30 episodes per cell (20-40) to confirm with "
        "80% power (1 ties show none)."
    )


def test_ctrl_c_stops_the_campaign_and_leaves_no_process(tmp_path: Path) -> None:
    """A terminal's Ctrl-C (SIGINT to the whole process group) in the middle of a campaign: exit
    130 with one line, no traceback, and no process of the group left (the pool's workers and
    the planner processes of their replanners)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    root = Path(__file__).resolve().parents[1]
    cmd = [sys.executable, "-m", "sim.bench", "--quick", "--episodes", "1", "--strategies",
           "elastic", "--workers", "2", "--out-dir", str(tmp_path), "--no-plots"]  # fmt: skip

    def default_sigint() -> None:  # a child of a background job would inherit SIGINT ignored
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    proc = subprocess.Popen(
        cmd, cwd=root, start_new_session=True, preexec_fn=default_sigint,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 600.0  # a hang guard: imports and kernels compile first
        while len(busy_workers(proc.pid)) < 2 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()[1]
            time.sleep(0.01)
        running = len(busy_workers(proc.pid))  # an episode running in each worker
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=600)
    finally:
        proc.kill()
    assert running == 2, err  # the Ctrl-C came in the middle of the campaign
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted, no report written" in err.splitlines()[-1]
    deadline = time.monotonic() + 30.0  # a hang guard: ended processes may wait to be reaped
    while group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert group(proc.pid) == []


def busy_workers(pgid: int) -> set[int]:
    """The campaign's workers (process group ``pgid``, led by the campaign) that are running an
    elastic episode: those with a child, their replanner's planner process, which exists only
    while the episode defers Ctrl-C (:func:`sim.episode.run_episode`). A Ctrl-C then ends the
    episode; one that reaches an idle pool worker (before its first job, between two) kills it
    and breaks the pool (exit 1, a traceback)."""
    parent = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:  # gone meanwhile
                continue
            if fields[0] != "Z" and int(fields[2]) == pgid:
                parent[int(entry.name)] = int(fields[1])
    return {p for p in parent.values() if p in parent and p != pgid}


def group(pgid: int) -> list[int]:
    """Pids of the live processes in process group ``pgid``."""
    import os

    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if os.getpgid(int(entry.name)) == pgid:
                    pids.append(int(entry.name))
            except OSError:
                pass
    return pids


def test_schema_problems_names_each_break_and_accepts_every_latency() -> None:
    """A hand-made document: valid under each latency model, then broken one key at a time."""
    row = dict.fromkeys(EPISODE_KEYS)
    good = dict.fromkeys(STRATEGY_KEYS) | {"success_rate": 0.5, "success_ci": [0.2, 0.8]}
    for latency in ("measured", "none", 0.02):
        assert problems({"latency": latency, "strategies": {"a": good}, "episodes": [row]}) == []
    assert problems({"latency": "fast", "strategies": {}, "episodes": []}) == [
        "latency 'fast' is not 'measured', 'none' or seconds"
    ]
    lacking = {k: v for k, v in good.items() if k != "success_vs_oracle"}
    outside = good | {"success_ci": [0.6, 0.8]}
    doc = {"latency": "none", "strategies": {"a": lacking, "b": outside},
           "episodes": [{k: v for k, v in row.items() if k != "oracle_time"}]}  # fmt: skip
    assert problems(doc) == [
        "strategies.a lacks success_vs_oracle",
        "strategies.b: success_ci [0.6, 0.8] does not hold rate 0.5",
        "episodes[0] lacks oracle_time",
    ]
