"""What the benchmarks' reports share (:mod:`sim.bench.report`): tables, verdicts, provenance,
files."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest

from sim.bench.report import (
    CLAIM_MARKS,
    format_markdown,
    format_plain,
    machine_info,
    machine_line,
    verdict,
    write_json,
)

ROOT = Path(__file__).resolve().parent.parent


def test_plain_table_right_aligns_every_column() -> None:
    text = format_plain(["a", "bbb"], [["10", "2"], ["3", "4444"]])
    assert text.splitlines() == [" a   bbb", "--  ----", "10     2", " 3  4444"]
    assert format_plain(["x"], []).splitlines() == ["x", "-"]


def test_markdown_table_has_a_header_rule_and_rows() -> None:
    text = format_markdown(["a", "b"], [["1", "2"]])
    assert text.splitlines() == ["| a | b |", "|---:|---:|", "| 1 | 2 |"]


def test_verdict_words() -> None:
    assert verdict(True, "t", "d") == "[MET] t: d"
    assert verdict(False, "t", "d") == "[MISSED] t: d"
    assert verdict(None, "t", "d") == "[n/a] t: d"
    assert verdict(False, "c", "d", CLAIM_MARKS) == "[FAILS] c: d"


def test_machine_info_names_this_checkout_and_is_json() -> None:
    info = machine_info()
    for key in ("platform", "cpu", "python", "numpy", "date"):
        assert info[key]
    assert info["cpu_count"] >= 1
    head = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    )
    if head.returncode == 0:  # a git checkout: the commit is this one
        assert info["git_commit"] == head.stdout.strip()
    assert isinstance(info["git_modified"], list)
    json.dumps(info, allow_nan=False)
    line = machine_line(info)
    assert line.startswith(f"Machine: {info['cpu']} ({info['cpu_count']} CPUs")
    assert str(info["git_commit"]) in line and line.endswith(".")


def test_machine_line_lists_uncommitted_files() -> None:
    info = machine_info() | {"git_modified": ["sim/x.py"], "load_1min_at_start": None}
    line = machine_line(info)
    assert "with uncommitted sim/x.py." in line and "1-min load - at start" in line


def test_write_json_creates_parents_and_refuses_nan(tmp_path: Path) -> None:
    path = write_json(tmp_path / "a" / "b.json", {"x": 1.5, "y": None})
    assert json.loads(path.read_text()) == {"x": 1.5, "y": None}
    with pytest.raises(ValueError):
        write_json(tmp_path / "c.json", {"x": math.nan})
    assert not (tmp_path / "c.json").exists()
