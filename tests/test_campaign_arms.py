"""The campaign's arm axis (``python -m sim.bench --arms``): every cell on every arm, the arm
in every record with its joint-limit and self-collision counts, the oracle only where it has a
ceiling (the paper's two links), the arms side by side in the report; an unknown arm is bad
usage."""

from __future__ import annotations

import json

import pytest

from sim.bench.__main__ import main

ARGS = [
    "--strategies", "elastic,oracle", "--arms", "paper,3link", "--modes", "moving",
    "--counts", "2", "--speeds", "1", "--episodes", "2", "--duration", "5",
    "--latency", "none", "--workers", "1", "--no-plots",
]  # fmt: skip


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, str]:
    out = tmp_path_factory.mktemp("arms")
    path = out / "arms.json"
    with open(out / "arms.txt", "w") as stream:
        assert main([*ARGS, "--out-dir", str(out), "--json", str(path)], stream=stream) == 0
    return json.loads(path.read_text()), (out / "bench-campaign.md").read_text()


def test_every_cell_runs_on_every_arm_and_the_oracle_only_on_two_links(campaign) -> None:
    doc, _ = campaign
    rows = doc["episodes"]
    seen = {(r["strategy"], r["arm"], r["seed"]) for r in rows}
    assert seen == {
        ("elastic", "paper", 0), ("elastic", "paper", 1), ("elastic", "3link", 0),
        ("elastic", "3link", 1), ("oracle", "paper", 0), ("oracle", "paper", 1),
    }  # fmt: skip
    assert doc["meta"]["arms"] == ["paper", "3link"] and doc["meta"]["no_ceiling"] == ["3link"]
    for r in rows:
        assert r["limit_violations"] >= 0 and r["self_collisions"] >= 0
    mine = [r for r in rows if r["strategy"] == "elastic"]
    assert all(r["limit_violations"] == 0 and r["self_collisions"] == 0 for r in mine)


def test_the_report_puts_the_arms_side_by_side_and_says_which_has_a_ceiling(campaign) -> None:
    _, md = campaign
    assert "| moving | 2 | 1 |" in md and "| moving (3link) | 2 | 1 |" in md
    assert md.index("| moving | 2 | 1 |") < md.index("| moving (3link) | 2 | 1 |")
    assert "3link have no reference here" in md
    assert "elastic: no joint-limit violation and no self-collision" in md


def test_an_unknown_arm_is_bad_usage(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--arms", "paper,9link", "--strategies", "elastic"])
    assert exc.value.code == 2
    assert "unknown arms 9link" in capsys.readouterr().err
