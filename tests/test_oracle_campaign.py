"""The oracle in the campaign (sim.bench.oracle.campaign): its fields on every record, the metrics
against it, and the consistency check (no success where the bound says infeasible)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from sim.bench.__main__ import main
from sim.bench.campaign import build_report, markdown
from sim.bench.campaign.schema import cell_key, episode_key, problems
from sim.bench.oracle import OracleParams, solve
from sim.bench.oracle import campaign as oc
from sim.episode import EpisodeConfig

TINY = [
    "--strategies", "elastic,open-loop,oracle", "--modes", "moving,crossing", "--counts", "2",
    "--speeds", "2", "--episodes", "1", "--duration", "4", "--no-plots",
    "--executor", "serial",
]  # fmt: skip


@pytest.fixture(scope="module")
def doc(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("oracle-bench")
    path = out / "c.json"
    with open(out / "c.txt", "w") as stream:
        assert main([*TINY, "--out-dir", str(out), "--json", str(path)], stream=stream) == 0
    text = (out / "bench-campaign.md").read_text()
    assert "## The ceiling: the oracle" in text
    doc: dict[str, Any] = json.loads(path.read_text())
    doc["markdown"] = text
    return doc


def test_every_episode_row_carries_its_layouts_oracle(doc: dict[str, Any]) -> None:
    rows = doc["episodes"]
    oracle = {episode_key(r): r for r in rows if r["strategy"] == "oracle"}
    assert len(oracle) == 2
    for r in rows:
        o = oracle[episode_key(r)]
        assert r["oracle_feasible"] == o["oracle_feasible"]
        assert r["oracle_success"] == o["success"]
        assert r["oracle_time"] == (o["time_to_goal"] if o["success"] else None)
        if r["oracle_success"]:
            assert r["oracle_feasible"]  # a replayed witness is a controller the bound allows
    for name, m in doc["strategies"].items():
        eps = [r for r in rows if r["strategy"] == name]
        solved = sum(r["oracle_success"] for r in eps)
        ok = sum(r["success"] for r in eps)
        assert m["success_vs_oracle"] == (pytest.approx(ok / solved) if solved else None)


def test_the_ceiling_is_no_rival_and_the_document_keeps_the_schema(doc: dict[str, Any]) -> None:
    """The oracle is left out of best-in-cell, the paired tables against elastic and target 1;
    its verdicts fill the schema's oracle fields and every row's success_vs_oracle."""
    assert problems(doc) == []
    for c in doc["cells"]:
        assert c["leader"] != "oracle" and "oracle" not in c["p"] and "oracle" not in c["tie"]
    assert "oracle" not in doc["paired"] and "open-loop" in doc["paired"]
    assert all(m["best"] != "oracle" for m in doc["targets"][0]["misses"])
    for row in doc["rows"]:
        eps = [
            r
            for r in doc["episodes"]
            if r["strategy"] == row["strategy"] and cell_key(r) == cell_key(row)
        ]
        solved = sum(r["oracle_success"] for r in eps)
        ok = sum(r["success"] for r in eps)
        assert row["success_vs_oracle"] == (pytest.approx(ok / solved) if solved else None)


def test_the_campaign_is_consistent_with_the_bound(doc: dict[str, Any]) -> None:
    rows = doc["episodes"]
    assert any(r["oracle_feasible"] is False for r in rows)  # the check has something to check
    assert any(r["oracle_success"] for r in rows)
    assert not [r for r in rows if r["success"] and r["oracle_feasible"] is False]
    # what the bound assumes of every controller: the joint speed limit (1 rad/s here)
    assert all(r["joint_speed_max"] <= 1.0 + 1e-9 for r in rows)
    assert doc["oracle"]["consistent"] and doc["oracle"]["violations"] == []
    for r in rows:  # each failed elastic episode says what the oracle made of it
        if r["strategy"] == "elastic" and not r["success"]:
            note = oc.verdict_note(r)
            assert note and note in doc["markdown"]


def test_no_strategy_arrives_before_the_bounds_earliest_arrival(doc: dict[str, Any]) -> None:
    """Before its first contact (a touch moves the obstacles off their recorded future), no
    strategy reaches the goal earlier than the bound's earliest arrival."""
    for r in (r for r in doc["episodes"] if r["strategy"] == "oracle"):
        config = EpisodeConfig(
            mode=r["mode"], n_obstacles=r["count"], speed=r["speed"], seed=r["seed"],
            duration=4.0, legs=2,
        )  # fmt: skip
        bound = solve(config, OracleParams(always_bound=True)).bound_ticks
        assert bound is not None
        for other in doc["episodes"]:
            if episode_key(other) != episode_key(r) or not other["leg_times"]:
                continue
            touch = (other["first_contact"] or {}).get("time", float("inf"))
            if other["leg_times"][0] < touch:
                assert bound[0] is not None
                assert other["leg_times"][0] >= bound[0] * config.dt - 1e-9


def _record(strategy: str, seed: int, **kw: Any) -> dict[str, Any]:
    r = {
        "strategy": strategy, "mode": "moving", "count": 4, "speed": 1.0, "seed": seed,
        "success": False, "contacts": 0, "goals_reached": 0, "time_to_goal": None,
        "first_contact": None,
    }  # fmt: skip
    r.update(kw)
    return r


def _records() -> list[dict[str, Any]]:
    """Four layouts: solved by the oracle in 0.8 + 0.8 s (seeds 0, 1), feasible but unsolved
    (2), infeasible (3); elastic solves seed 0 in twice the time, touches in seed 1, and
    succeeds where the oracle's witness did not (seed 2)."""
    ok = {"success": True, "goals_reached": 2, "time_to_goal": 1.6}
    return [
        _record("oracle", 0, oracle_feasible=True, **ok),
        _record("oracle", 1, oracle_feasible=True, **ok),
        _record("oracle", 2, oracle_feasible=True),
        _record("oracle", 3, oracle_feasible=False),
        _record("elastic", 0, success=True, goals_reached=2, time_to_goal=3.2),
        _record("elastic", 1, contacts=3, goals_reached=1, time_to_goal=None),
        _record("elastic", 2, success=True, goals_reached=2, time_to_goal=4.0),
        _record("elastic", 3),
    ]


def test_metrics_against_the_oracle_on_known_records() -> None:
    records = _records()
    oc.attach(records)
    m = oc.metrics([r for r in records if r["strategy"] == "elastic"])
    assert m["oracle_successes"] == 2 and m["successes"] == 2
    assert m["success_vs_oracle"] == 1.0
    assert (m["avoidable_contacts"], m["avoidable_contact_episodes"]) == (3, 1)
    assert (m["failures"], m["infeasible_failures"], m["infeasible_share"]) == (2, 1, 0.5)
    assert m["time_ratio_n"] == 1 and m["time_ratio_p50"] == pytest.approx(2.0)
    assert m["beyond_witness"] == 1
    assert [r["seed"] for r in oc.missed(records)] == [1]
    assert oc.violations(records) == []


def test_a_success_the_bound_calls_infeasible_is_reported_loudly(tmp_path: Path) -> None:
    records = _records()
    records[-1] = _record("elastic", 3, success=True, goals_reached=2, time_to_goal=2.0)
    for r in records:
        r.update(
            min_clearance=1.0, strip_breaks=0, fallbacks=0, fallback_failures=0, holds=0,
            path_length=1.0, tick_ms=[0.1], tick_ms_all=[0.1], contact_modes={}, reasons={},
            index=0,
        )  # fmt: skip
    meta = {
        "modes": ["moving"], "counts": [4], "speeds": [1.0], "episodes": 4, "seed": 0,
        "duration": 4.0, "rate": 100.0, "control_intervals": {}, "workers": 1,
        "executor": "serial", "infeasible": {}, "skipped": {}, "latency": "none",
    }  # fmt: skip
    report = build_report(records, ["elastic", "oracle"], meta, 1.0)
    assert not report["oracle"]["consistent"]
    assert [v["seed"] for v in report["oracle"]["violations"]] == [3]
    assert "BOUND VIOLATED" in markdown(report)


def test_replay_command_of_a_missed_episode() -> None:
    records = _records()
    oc.attach(records)
    report = {"episodes": records, "meta": {"duration": 10.0}}
    lines = oc.missed_lines(report)
    assert any(
        "python -m sim.dynamic --obstacles moving --n 4 --speed 1 --seed 1" in x for x in lines
    )


def test_oracle_params_are_checked() -> None:
    with pytest.raises(ValueError, match="cells_per_tick"):
        OracleParams(cells_per_tick=0)
    with pytest.raises(ValueError, match="slack"):
        OracleParams(slack=-1.0)
    config = EpisodeConfig(n_obstacles=0, duration=2.0, legs=2)
    with pytest.raises(ValueError, match="does not cover"):
        from sim.bench.oracle import record_future

        solve(replace(config, duration=3.0), None, record_future(config))


def test_command_line_solves_one_episode_and_lists_a_campaigns_misses(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from sim.bench.oracle.__main__ import main as oracle_main

    argv = ["--obstacles", "moving", "--n", "2", "--speed", "2", "--duration", "3"]
    assert oracle_main([*argv, "--no-record"]) == 0
    out = capsys.readouterr().out
    assert "feasible" in out and "arrives at ticks 79 and 208" in out
    assert "python -m sim.dynamic --obstacles moving --n 2 --speed 2 --seed 0" in out
    records = _records()
    oc.attach(records)
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"episodes": records, "meta": {"duration": 10.0}}))
    assert oracle_main(["--missed", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].endswith("1 episodes the oracle solved and elastic did not")
    assert lines[1].startswith("python -m sim.dynamic --obstacles moving --n 4 --speed 1 --seed 1")
    with pytest.raises(SystemExit) as stop:
        oracle_main(["--missed", str(tmp_path / "absent.json")])
    assert stop.value.code == 2


def test_the_oracle_replays_its_witness_under_any_campaign_latency() -> None:
    """The oracle computes nothing during its episode, so the campaign runs it with latency "none"
    whatever its own: a fixed charge of 5 ticks (which would leave the player's tick counter five
    times behind the world) and "measured" give the record of "none"; the factory itself refuses
    any other latency rather than replay a witness out of step with the world."""
    import numpy as np

    from sim.bench.campaign.jobs import Job, run_job
    from sim.bench.oracle import OracleFactory
    from sim.episode import make_arm

    base = EpisodeConfig(mode="moving", n_obstacles=2, speed=2.0, duration=3.0, legs=2)
    keys = ("success", "goals_reached", "contacts", "time_to_goal", "ticks", "oracle_feasible")
    records = [
        run_job(Job(0, "oracle", replace(base, latency=latency)))
        for latency in ("none", 5 * base.dt, "measured")
    ]
    assert records[0]["success"] and records[0]["goals_reached"] == 2
    for r in records[1:]:
        assert {k: r[k] for k in keys} == {k: records[0][k] for k in keys}
    config = replace(base, latency=5 * base.dt)
    with pytest.raises(ValueError, match="latency 'none'"):
        OracleFactory()(make_arm(config), np.zeros(2), config)
