"""The campaign's dynamics axis (``python -m sim.bench --dynamics``): every cell under every
dynamics, the dynamics in every record and key with its violation counts, the oracle once per
layout without rate limits and attached to the limited records too, the dynamics side by side in
the report; bad names are bad usage."""

from __future__ import annotations

import json

import pytest

from elastic.errors import InputError
from sim.bench.__main__ import main
from sim.bench.campaign.dynamics import dynamics_name, parse_dynamics
from sim.bench.campaign.jobs import episode_configs, reproduce
from sim.bench.campaign.schema import cell_key, episode_key, mode_label
from sim.episode import EpisodeConfig

ARGS = [
    "--strategies", "elastic,oracle", "--dynamics", "none,accel2,accel2-jerk20",
    "--modes", "moving", "--counts", "2", "--speeds", "1", "--episodes", "1", "--duration", "5",
    "--latency", "none", "--workers", "1", "--no-plots",
]  # fmt: skip


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, str]:
    out = tmp_path_factory.mktemp("dynamics")
    path = out / "dynamics.json"
    with open(out / "dynamics.txt", "w") as stream:
        assert main([*ARGS, "--out-dir", str(out), "--json", str(path)], stream=stream) == 0
    return json.loads(path.read_text()), (out / "bench-campaign.md").read_text()


def test_every_cell_runs_under_every_dynamics_and_the_oracle_once(campaign) -> None:
    doc, _ = campaign
    rows = doc["episodes"]
    seen = sorted((r["strategy"], r["dynamics"]) for r in rows)
    assert seen == [
        ("elastic", "accel2"), ("elastic", "accel2-jerk20"), ("elastic", "none"),
        ("oracle", "none"),
    ]  # fmt: skip
    assert doc["meta"]["dynamics"] == ["none", "accel2", "accel2-jerk20"]
    oracle = next(r for r in rows if r["strategy"] == "oracle")
    for r in rows:
        assert r["accel_violations"] == 0 and r["jerk_violations"] == 0
        assert r["oracle_success"] == oracle["success"]  # the velocity-limited ceiling


def test_the_report_puts_the_dynamics_side_by_side(campaign) -> None:
    _, md = campaign
    lines = [
        "| moving | 2 | 1 |",
        "| moving (accel2) | 2 | 1 |",
        "| moving (accel2-jerk20) | 2 | 1 |",
    ]
    assert all(line in md for line in lines)
    assert md.index(lines[0]) < md.index(lines[1]) < md.index(lines[2])
    assert "The oracle is velocity-limited" in md
    assert "elastic: no acceleration or jerk violation" in md


def test_names_keys_and_replay() -> None:
    assert parse_dynamics("none") == (None, None)
    assert parse_dynamics("accel2.5-jerk20") == (2.5, 20.0)
    assert parse_dynamics("jerk5") == (None, 5.0)
    for bad in ("", "accel", "accel0", "jerk-1", "accel2jerk3", "accel2-", "fast"):
        with pytest.raises(InputError):
            parse_dynamics(bad)
    base = EpisodeConfig(duration=1.0)
    configs = episode_configs(["moving"], [2], [1.0], 1, 0, base, dynamics=["none", "accel2.0"])
    assert [dynamics_name(c) for c in configs] == ["none", "accel2"]
    assert configs[1].max_joint_accel == 2.0 and configs[1].max_joint_jerk is None
    row = {"mode": "moving", "count": 2, "speed": 1.0, "seed": 0, "dynamics": "accel2-jerk20"}
    old = {k: v for k, v in row.items() if k != "dynamics"}  # a record from before the axis
    assert cell_key(old)[-1] == "none" and episode_key(row)[-1] == "accel2-jerk20"
    assert cell_key(row) != cell_key(old)
    assert mode_label(row) == "moving (accel2-jerk20)" and mode_label(old) == "moving"
    assert "--max-joint-accel 2 --max-joint-jerk 20" in reproduce(row, 20.0)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--dynamics", "none,fast"], "unknown dynamics 'fast'"),
        (["--dynamics", "accel2", "--max-joint-accel", "2"], "not both"),
    ],
)
def test_bad_dynamics_are_bad_usage(argv: list[str], message: str, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--strategies", "elastic"])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
