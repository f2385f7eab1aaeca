"""The campaign benchmark (``python -m sim.bench``): a tiny campaign's JSON, executor
independence, bad usage, reason classes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim.bench.__main__ import main
from sim.bench.campaign import LEGS, reason_class, strip_wall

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
    "2",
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
    assert (out / "bench-campaign.md").read_text().startswith("# Campaign benchmark")
    return docs[0], docs[1]


def test_tiny_campaign_json_has_the_keys(campaigns: tuple[dict, dict]) -> None:
    doc = campaigns[0]
    assert set(doc["strategies"]) == {"elastic", "open-loop"}
    for name, m in doc["strategies"].items():
        for key in ("success_rate", "contacts", "episodes", "tick_ms_p50", "tick_ms_p99"):
            assert key in m, (name, key)
        assert m["episodes"] == 2
        assert 0.0 <= m["success_rate"] <= 1.0
        assert m["tick_ms_p50"] <= m["tick_ms_p99"] <= m["tick_ms_p999"] <= m["tick_ms_max"]
    assert doc["latency"] == "none" and doc["meta"]["episode_config"]["latency"] == "none"
    rows = doc["rows"]
    assert {(r["strategy"], r["mode"], r["n_obstacles"], r["speed"]) for r in rows} == {
        ("elastic", "moving", 2, 1.5),
        ("open-loop", "moving", 2, 1.5),
    }
    # Independent recount of the success rate from the per-episode records.
    for name, m in doc["strategies"].items():
        eps = [e for e in doc["episodes"] if e["strategy"] == name]
        ok = [e["goals_reached"] >= LEGS and e["contacts"] == 0 for e in eps]
        assert m["success_rate"] == pytest.approx(sum(ok) / len(ok))
        assert m["contacts"] == sum(e["contacts"] for e in eps)
        assert sorted(e["seed"] for e in eps) == [0, 1]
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
        deadline = time.monotonic() + 60.0  # imports and kernel compilation come first
        while len(group(proc.pid)) < 3 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        assert len(group(proc.pid)) >= 3  # the campaign, its workers (and planner processes)
        time.sleep(1.0)  # episodes running in both workers
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted, no report written" in err.splitlines()[-1]
    time.sleep(0.5)
    assert group(proc.pid) == []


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
