"""``python -m sim.bench.startup``: its report and its figures' meaning (no timing asserted)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim.bench.startup.__main__ import main
from sim.bench.startup.measure import quantiles


def test_the_report_has_every_figure_and_verdict(tmp_path: Path) -> None:
    assert main(["--repeats", "1", "--empty-repeats", "0", "--requests", "3",
                 "--out-dir", str(tmp_path)]) == 0  # fmt: skip
    doc = json.loads((tmp_path / "bench-startup.json").read_text())
    (probe,) = doc["probes"]["as is"]
    assert probe["build_s"] > 0.0
    assert 0.0 <= probe["first_motion_s"] <= 1.0  # the arm moved within the probe's second
    assert probe["loop_specialisations"] == {}  # nothing compiled in the loop after warm-up
    trips = doc["round_trips"]
    assert len(trips["round_trip_s"]) == 3
    columns = (trips[k] for k in ("round_trip_s", "plan_s", "overhead_s"))
    for rt, plan, over in zip(*columns, strict=True):
        assert rt >= plan > 0.0 and over == pytest.approx(rt - plan)
    text = (tmp_path / "bench-startup.md").read_text()
    assert "first motion within 50 ms, kernel cache as is" in text
    assert "the worker's round trip <= 2 ms at p99" in text


def test_quantiles_of_a_known_list() -> None:
    q = quantiles([5.0, 1.0, 2.0, 3.0, 4.0])
    assert q == {"first": 5.0, "p50": 3.0, "p99": pytest.approx(4.96), "max": 5.0}


@pytest.mark.parametrize(
    "argv", [["--repeats", "0"], ["--requests", "0"], ["--empty-repeats", "-1"]]
)
def test_bad_usage_exits_2(argv: list[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2


def test_a_slow_first_request_is_reported_as_missed() -> None:
    """The first round trip is judged against the others' median, not their tail."""
    from sim.bench.startup.__main__ import report

    trips = {"round_trip_s": [0.006] + [0.002] * 99, "plan_s": [0.001] * 100,
             "overhead_s": [0.005] + [0.001] * 99}  # fmt: skip
    from sim.bench.report import machine_info

    res = {"machine": machine_info(), "requests": 100, "probes": {"as is": [], "empty": []},
           "round_trips": trips}  # fmt: skip
    text = report(res)
    assert "[MISSED] the worker's first request as fast as the others" in text
    trips["round_trip_s"][0] = 0.0025
    assert "[MET] the worker's first request as fast as the others" in report(res)
