"""``python -m sim.bench.docs``: docs/BENCHMARKS.md from the reports under logs/ (known reports
give known sections with their command and commit; a missing report says not run)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from sim.bench import docs
from sim.bench.docs import BENCHMARKS, Benchmark, provenance, render, report_body
from sim.bench.success import main as success_main

MACHINE: dict[str, Any] = {
    "platform": "Linux-test",
    "cpu": "Test CPU",
    "cpu_count": 2,
    "load_1min_at_start": 0.375,
    "python": "3.11.0",
    "numpy": "2.0.0",
    "ompl": None,
    "date": "2030-01-02T03:04:05+00:00",
    "git_commit": "abc1234",
    "git_modified": [],
}
PAPER_MD = """# The paper's Tables 1a-2b, reproduced

Command: `python -m sim.bench.paper --quick`

Machine: Test CPU (2 CPUs, 1-min load 0.38 at start), Linux-test; 2030-01-02, commit abc1234.

Ours: median wall time.

## Table 1a

| res deg | bezier ms |
|---:|---:|
| 5 | 1.23 |
| 20 | 0.45 |

## Plots

![bench-paper](bench-paper.png)

## Targets

- [MET] paper's global at 1 deg under 5 ms
"""
PAPER = next(b for b in BENCHMARKS if b.stem == "bench-paper")


def _write(d: Path, stem: str, doc: dict[str, Any], md: str) -> None:
    d.mkdir(parents=True, exist_ok=True)
    (d / f"{stem}.json").write_text(json.dumps(doc))
    (d / f"{stem}.md").write_text(md)


def _section(text: str, title: str) -> str:
    """The text of the ``## title`` section of a rendered document."""
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start : len(text) if end < 0 else end]


def test_a_known_report_gives_its_rows_command_and_commit(tmp_path: Path) -> None:
    doc = {"config": {"command": "python -m sim.bench.paper --quick"}, "machine": MACHINE}
    _write(tmp_path, "bench-paper", doc, PAPER_MD)
    text = render([tmp_path])
    paper = _section(text, PAPER.title)
    lines = paper.splitlines()
    assert "| 5 | 1.23 |" in lines and "| 20 | 0.45 |" in lines and "|---:|---:|" in lines
    assert "### Table 1a" in lines and "### Targets" in lines  # demoted under the section
    assert "- Command: `python -m sim.bench.paper --quick`" in lines
    assert "- Commit: `abc1234`" in lines
    assert "- Date: 2030-01-02T03:04:05+00:00" in lines
    assert any(x.startswith("- Machine: 1-minute load 0.38 at the start, 2 CPUs") for x in lines)
    # The report's title, its own command and machine lines and its plots are not repeated.
    assert "Tables 1a-2b, reproduced" not in paper and "Machine: Test CPU" not in paper
    assert "![" not in paper and "### Plots" not in paper
    # The index names the run too.
    row = next(x for x in text.splitlines() if x.startswith(f"| [{PAPER.title}]"))
    assert "`python -m sim.bench.paper --quick`" in row and "`abc1234`" in row and "0.38" in row


def test_benchmarks_without_a_report_are_listed_as_not_run(tmp_path: Path) -> None:
    text = render([tmp_path])
    for bench in BENCHMARKS:
        section = _section(text, bench.title)
        assert "Not run" in section and f"`{bench.command}`" in section
        row = next(x for x in text.splitlines() if x.startswith(f"| [{bench.title}]"))
        assert "| not run |" in row
    assert "- Command:" not in text


def test_half_a_report_or_a_broken_json_is_not_a_report(tmp_path: Path) -> None:
    (tmp_path / "bench-paper.md").write_text(PAPER_MD)  # no JSON: no provenance
    (tmp_path / "bench-tick.json").write_text("{ torn")
    (tmp_path / "bench-tick.md").write_text("# t\n\n| a |\n|---|\n| 1 |\n")
    text = render([tmp_path])
    paper = _section(text, PAPER.title)
    assert "Not run" in paper and "bench-paper.json` is missing" in paper and "1.23" not in paper
    tick = _section(text, "The tick cost")
    assert "Not run" in tick and "does not parse" in tick and "| 1 |" not in tick


@pytest.mark.parametrize(
    "doc",
    [
        {"command": "C", "machine": MACHINE},  # success, ompl, bezier_n, global_n, scaling
        {"config": {"command": "C"}, "machine": MACHINE},  # paper, tick
        {"wall_clock": {"seconds": 1.0, "command": "C", **MACHINE}},  # campaign, mppi sweep
        {"meta": {"command": "C"}, "wall_clock": {"seconds": 1.0, **MACHINE}},  # fabrics tune
    ],
)
def test_provenance_is_found_where_each_writer_stores_it(doc: dict[str, Any]) -> None:
    p = provenance(doc)
    assert (p.command, p.commit, p.date, p.load, p.cpus) == (
        "C",
        "abc1234",
        MACHINE["date"],
        0.375,
        2,
    )
    assert p.versions == "Python 3.11.0, numpy 2.0.0, OMPL not installed"


def test_uncommitted_changes_are_named(tmp_path: Path) -> None:
    modified = [f"sim/m{i}.py" for i in range(7)]
    doc = {"command": "python -m sim.bench.ompl", "machine": {**MACHINE, "git_modified": modified}}
    _write(tmp_path, "bench-ompl", doc, "# OMPL\n\n| a |\n|---|\n| 1 |\n")
    text = render([tmp_path])
    assert "- Commit: `abc1234`, with uncommitted changes to `sim/m0.py`" in text
    assert "`sim/m4.py` and 2 more" in text and "`sim/m5.py`" not in text
    row = next(x for x in text.splitlines() if x.startswith("| [OMPL with a fair check]"))
    assert "`abc1234`+" in row


def test_a_later_directory_wins_and_the_output_depends_on_the_reports_alone(
    tmp_path: Path,
) -> None:
    old, new = tmp_path / "logs", tmp_path / "big"
    for d, commit in ((old, "0ld0ld0"), (new, "ne1ne1n")):
        doc = {"wall_clock": {"command": f"python -m sim.bench --out-dir {d}", **MACHINE}}
        doc["wall_clock"]["git_commit"] = commit
        _write(d, "bench-campaign", doc, "# Campaign\n\n## Per strategy\n\n| s |\n|---|\n| e |\n")
    text = render([old, new])
    campaign = _section(text, "The campaign")
    assert "`ne1ne1n`" in campaign and "0ld0ld0" not in campaign
    assert render([old, new]) == text  # no time stamp of its own: regenerating changes nothing


def test_report_body_demotes_headings_escapes_tags_and_keeps_fenced_code() -> None:
    md = (
        "# Title\n\n## A\n\n| f | n |\n|---|---|\n| ~:0(<method 'x'>) | 2 |\n\n"
        "p99 < 1 ms, `<kept>`\n\n### B\n\n```bash\n# a comment, not a heading\n```\n\n## Empty\n"
    )
    body = report_body(md)
    assert body[0] == "### A" and "#### B" in body
    assert "| ~:0(&lt;method 'x'>) | 2 |" in body
    assert "p99 < 1 ms, `<kept>`" in body
    assert "# a comment, not a heading" in body
    assert "### Empty" not in body and body[-1] == "```"


def test_a_real_benchmark_report_renders_with_its_command_and_commit(tmp_path: Path) -> None:
    """The success benchmark's own writer (2 scenes), then the generator on its output."""
    logs = tmp_path / "logs"
    assert success_main(["--scenes", "2", "--seed", "0", "--out-dir", str(logs)]) == 0
    stored = json.loads((logs / "bench-success.json").read_text())
    section = _section(render([logs]), "The planners' success rates")
    assert f"- Command: `python -m sim.bench.success --scenes 2 --seed 0 --out-dir {logs}`" in (
        section
    )
    commit = stored["machine"]["git_commit"]
    assert (f"- Commit: `{commit}`" if commit else "- Commit: not stored") in section
    rows = [x for x in (logs / "bench-success.md").read_text().splitlines() if x.startswith("|")]
    assert len(rows) == 2 + 6  # header, rule, 2 query kinds x 3 planners
    assert all(row in section.splitlines() for row in rows)


def test_every_benchmark_stem_is_one_a_writer_writes() -> None:
    """A report renamed in a writer and not here would be listed as not run forever."""
    root = Path(docs.__file__).parent
    sources = "".join(p.read_text() for p in root.rglob("*.py") if p.name != "docs.py")
    for bench in BENCHMARKS:
        # A writer names the file in full, or passes its stem to sim.bench.cli.publish.
        published = f'"{bench.stem}", ' in sources
        assert published or f"{bench.stem}.json" in sources, bench.stem
        assert published or f"{bench.stem}.md" in sources, bench.stem
    assert len({b.stem for b in BENCHMARKS}) == len(BENCHMARKS)
    assert len({b.title for b in BENCHMARKS}) == len(BENCHMARKS)


def test_main_writes_the_file_and_bad_usage_exits_2(tmp_path: Path, capsys) -> None:
    out = tmp_path / "docs" / "BENCHMARKS.md"
    _write(tmp_path, "bench-paper", {"config": {"command": "c"}, "machine": MACHINE}, PAPER_MD)
    assert docs.main(["--logs", str(tmp_path), "--out", str(out)]) == 0
    assert out.read_text() == render([tmp_path])
    assert f"1 of {len(BENCHMARKS)} benchmarks" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        docs.main(["--logs", str(tmp_path / "nope"), "--out", str(out)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such directory" in err


def test_a_custom_benchmark_list_renders_in_its_order(tmp_path: Path) -> None:
    mine = (Benchmark("b-two", "Two", "run two", "Second."), Benchmark("b-one", "One", "x", "."))
    text = render([tmp_path], mine)
    assert text.index("## Two") < text.index("## One")
