"""``python -m sim.bench.docs``: write ``docs/BENCHMARKS.md`` from the benchmarks' reports.

Every benchmark program writes ``<out-dir>/<stem>.md`` (its tables) and ``<stem>.json`` (its data
with its provenance: the command line, the machine and its load, the date, the git commit and the
uncommitted files it ran with; :func:`sim.bench.report.machine_info`). This program reads both
for each benchmark of :data:`BENCHMARKS` and writes one section per benchmark: a list naming the
command, the commit, the date and the load, then the report's own Markdown, its headings demoted
below the section's and its title, command and machine lines replaced by that list (its plots,
which stay in ``logs/``, are left out). A benchmark without a report is listed as not run, with
the command that would run it. The output depends on the reports alone (no time stamp of its
own), so regenerating from the same reports changes nothing.

Example::

    python -m sim.bench.paper --resolutions 1 --repeats 3 --clock cpu
    python -m sim.bench.docs                          # logs/ -> docs/BENCHMARKS.md
    python -m sim.bench.docs --logs logs --logs logs/big --out docs/BENCHMARKS.md

Exit status 0 after writing, 2 for bad usage (one line on stderr).
"""

from __future__ import annotations

import json
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sim.bench.report.files import write_text
from sim.cli import EXIT_OK, Parser

PROG = "python -m sim.bench.docs"
OUT = Path("docs/BENCHMARKS.md")
LOGS = Path("logs")


@dataclass(frozen=True)
class Benchmark:
    """One benchmark program and where its report is.

    Attributes:
        stem: the report's file name without suffix (``<stem>.md``, ``<stem>.json``).
        title: the section's heading.
        command: a command that runs it, shown when it has not run.
        about: what it measures, one sentence.
    """

    stem: str
    title: str
    command: str
    about: str


BENCHMARKS: tuple[Benchmark, ...] = (
    Benchmark(
        "bench-paper",
        "The paper's tables",
        "python -m sim.bench.paper --repeats 7 --clock cpu",
        "The paper's Tables 1a-2b (PARK -> GOAL on its four scenes at its resolutions), our "
        "planners and OMPL beside the paper's times, and the paper's claims checked.",
    ),
    Benchmark(
        "bench-success",
        "The planners' success rates",
        "python -m sim.bench.success --scenes 300 --seed 0",
        "The Bezier planner (paper variant and improved) and the grid search on seeded random "
        "scenes.",
    ),
    Benchmark(
        "bench-ompl",
        "OMPL with a fair check",
        "python -m sim.bench.ompl --repeats 7 --clock cpu",
        "OMPL's validity checks and planners beside the Bezier planner, on the paper's scenes "
        "and on random queries whose straight line collides.",
    ),
    Benchmark(
        "bench-tick",
        "The tick cost",
        "python -m sim.bench.tick",
        "ElasticStrip.update and Replanner.step per tick over strip sizes and obstacle counts, "
        "beside from-scratch replanning.",
    ),
    Benchmark(
        "bench-startup",
        "The start-up",
        "python -m sim.bench.startup --repeats 5 --empty-repeats 1 --requests 200",
        "The arm's first motion after a controller is built (kernel cache as is, and empty), "
        "kernels compiled inside the loop, and the plan worker's round trips.",
    ),
    Benchmark(
        "bench-bezier-n",
        "n-link Bezier beside OMPL",
        "python -m sim.bench.bezier_n --repeats 3 --queries 10",
        "The n-link Bezier planner against OMPL RRT-Connect on blocked queries, 3, 5 and 7 links.",
    ),
    Benchmark(
        "bench-global-n",
        "The n-link GlobalPlanner beside OMPL",
        "python -m sim.bench.global_n --queries 10 --arms 3link,5link",
        "The GlobalPlanner for 3 and 5 links against OMPL RRT-Connect.",
    ),
    Benchmark(
        "bench-campaign",
        "The campaign",
        "python -m sim.bench --strategies elastic,mppi,fabrics,oracle "
        "--modes moving,crossing,mixed --counts 3,6,9 --speeds 1,2 --episodes 4 --workers 2",
        "Seeded episodes of the demo's loop for every strategy over obstacle modes, counts and "
        "speeds, against the oracle's ceiling (see CAMPAIGN.md).",
    ),
    Benchmark(
        "bench-scaling",
        "The campaign on Dask",
        "python -m sim.bench.scaling --repeats 3 --episodes 1",
        "The campaign's episodes on a Dask local cluster against the process pool, 1 and 2 "
        "workers.",
    ),
    Benchmark(
        "mppi-sweep",
        "MPPI tuning sweep",
        "python -m sim.bench.mppi_sweep --vary samples=64,128,512 --workers 2",
        "MPPI's parameters varied against its defaults on held-out seeds.",
    ),
    Benchmark(
        "fabrics-tune",
        "Fabrics tuning sweep",
        "python -m sim.bench.strategies.fabrics_tune --workers 2",
        "The fabrics peer's goal weight, body margin and collision terms on held-out seeds "
        "(see FABRICS.md).",
    ),
)
"""Every benchmark, in the order of docs/BENCHMARKS.md."""


@dataclass(frozen=True)
class Provenance:
    """What a report says about the run that wrote it (None where it does not say)."""

    command: str | None
    commit: str | None
    modified: tuple[str, ...]
    date: str | None
    load: float | None
    cpus: int | None
    cpu: str | None
    versions: str | None


def _at(doc: Any, *keys: str) -> Any:
    """``doc[k0][k1]...``, or None when a key is missing or a level is not a dict."""
    for k in keys:
        if not isinstance(doc, dict) or k not in doc:
            return None
        doc = doc[k]
    return doc


COMMAND_KEYS: tuple[tuple[str, ...], ...] = (
    ("command",),
    ("config", "command"),
    ("wall_clock", "command"),
    ("meta", "command"),
)
"""Where the benchmarks store their command line, the first that holds one wins."""
MACHINE_KEYS: tuple[tuple[str, ...], ...] = (("machine",), ("wall_clock",))
"""Where they store :func:`~sim.bench.report.machine_info` (the campaign and the sweeps keep it
in ``wall_clock`` with their run time)."""


def provenance(doc: dict[str, Any]) -> Provenance:
    """The command, commit, uncommitted files, date and load a report's JSON stores."""
    command = next((c for keys in COMMAND_KEYS if (c := _at(doc, *keys))), None)
    machine = next((m for keys in MACHINE_KEYS if isinstance(m := _at(doc, *keys), dict)), {})
    load = machine.get("load_1min_at_start")
    return Provenance(
        command=str(command) if command else None,
        commit=machine.get("git_commit"),
        modified=tuple(machine.get("git_modified") or ()),
        date=machine.get("date"),
        load=float(load) if isinstance(load, (int, float)) else None,
        cpus=machine.get("cpu_count"),
        cpu=machine.get("cpu"),
        versions=", ".join(
            f"{name} {machine[key] or 'not installed'}"
            for name, key in (("Python", "python"), ("numpy", "numpy"), ("OMPL", "ompl"))
            if key in machine
        )
        or None,
    )


def provenance_lines(p: Provenance, md_path: Path, json_path: Path) -> list[str]:
    """The bullet list that heads a benchmark's section."""
    commit = f"`{p.commit}`" if p.commit else "not stored"
    if p.modified:
        shown = ", ".join(f"`{m}`" for m in p.modified[:5])
        more = f" and {len(p.modified) - 5} more" if len(p.modified) > 5 else ""
        commit += f", with uncommitted changes to {shown}{more}"
    machine = "not stored"
    if p.load is not None or p.cpus is not None:
        load = "-" if p.load is None else f"{p.load:.2f}"
        machine = f"1-minute load {load} at the start, {p.cpus} CPUs ({p.cpu})"
    if p.versions:
        machine += f"; {p.versions}"
    return [
        f"- Command: `{p.command}`" if p.command else "- Command: not stored",
        f"- Commit: {commit}",
        f"- Date: {p.date or 'not stored'}",
        f"- Machine: {machine}",
        f"- Report: `{md_path.as_posix()}`, `{json_path.as_posix()}`",
    ]


_HEADING = re.compile(r"^(#{1,6}) ")
_IMAGE = re.compile(r"^\s*!\[[^\]]*\]\([^)]*\)\s*$")
_DROPPED = ("Command: ", "Machine: ")  # said by the section's own list
_TAG_START = re.compile(r"<(?=[A-Za-z/!?])")  # would open an HTML tag: '<method ...>'


def _escape(line: str) -> str:
    """``<`` that would start an HTML tag escaped, except inside backtick code spans."""
    parts = line.split("`")
    return "`".join(p if i % 2 else _TAG_START.sub("&lt;", p) for i, p in enumerate(parts))


def _drop_empty_sections(lines: list[str]) -> list[str]:
    """Headings with nothing under them before the next heading of their level or above."""
    kept: list[str] = []
    for i, line in enumerate(lines):
        m = _HEADING.match(line)
        if m:
            after = next((x for x in lines[i + 1 :] if x.strip()), None)
            nxt = _HEADING.match(after) if after is not None else None
            if after is None or (nxt and len(nxt.group(1)) <= len(m.group(1))):
                continue
        kept.append(line)
    return kept


def report_body(markdown: str, depth: int = 2) -> list[str]:
    """A report's Markdown as the body of a section at heading ``depth``.

    The title (``#``) and the ``Command:`` and ``Machine:`` lines are dropped (the section's
    provenance list says them), every other heading goes ``depth - 1`` levels down (so ``##``
    becomes ``###`` under a ``##`` section), image lines are dropped (the plots stay in logs/),
    sections left empty go, runs of blank lines become one; fenced code is kept as it is.
    """
    out: list[str] = []
    fenced = False
    for line in markdown.splitlines():
        if line.startswith("```"):
            fenced = not fenced
            out.append(line)
            continue
        if fenced:
            out.append(line)
            continue
        m = _HEADING.match(line)
        if m and len(m.group(1)) == 1:
            continue
        if line.startswith(_DROPPED) or _IMAGE.match(line):
            continue
        if m:
            level = min(6, len(m.group(1)) + depth - 1)
            line = "#" * level + line[len(m.group(1)) :]
        out.append(_escape(line.rstrip()))
    out = _drop_empty_sections(out)
    squeezed: list[str] = []
    for line in out:
        if line or (squeezed and squeezed[-1]):
            squeezed.append(line)
    while squeezed and not squeezed[-1]:
        squeezed.pop()
    return squeezed


def find_report(bench: Benchmark, dirs: Sequence[Path]) -> tuple[Path, Path] | None:
    """``(md, json)`` of ``bench`` in the last of ``dirs`` that holds either, else None."""
    for d in reversed(dirs):
        md, js = d / f"{bench.stem}.md", d / f"{bench.stem}.json"
        if md.exists() or js.exists():
            return md, js
    return None


def section(bench: Benchmark, dirs: Sequence[Path]) -> tuple[list[str], Provenance | None]:
    """The Markdown of one benchmark's section, and its provenance (None when it has not run)."""
    head = [f"## {bench.title}", "", bench.about, ""]
    found = find_report(bench, dirs)
    if found is None:
        where = ", ".join(f"`{d.as_posix()}/`" for d in dirs)
        return [*head, f"Not run: no `{bench.stem}.json` in {where}. Run `{bench.command}`."], None
    md, js = found
    missing = [p for p in (md, js) if not p.exists()]
    if missing:
        return [
            *head,
            f"Not run: `{missing[0].as_posix()}` is missing (a report is both files). "
            f"Run `{bench.command}`.",
        ], None
    try:
        doc = json.loads(js.read_text())
    except (OSError, ValueError) as exc:
        return [*head, f"Not run: `{js.as_posix()}` does not parse ({exc})."], None
    if not isinstance(doc, dict):
        return [*head, f"Not run: `{js.as_posix()}` is not a report (not a JSON object)."], None
    prov = provenance(doc)
    body = report_body(md.read_text(), depth=2)
    return [*head, *provenance_lines(prov, md, js), "", *body], prov


def _index_row(bench: Benchmark, prov: Provenance | None) -> str:
    anchor = re.sub(r"[^a-z0-9 -]", "", bench.title.lower()).replace(" ", "-")
    if prov is None:
        return f"| [{bench.title}](#{anchor}) | not run | - | - | - |"
    load = "-" if prov.load is None else f"{prov.load:.2f}"
    commit = f"`{prov.commit}`" + ("+" if prov.modified else "") if prov.commit else "-"
    return (
        f"| [{bench.title}](#{anchor}) | `{prov.command or '-'}` | {commit} | "
        f"{(prov.date or '-')[:10]} | {load} |"
    )


def render(dirs: Sequence[Path], benchmarks: Sequence[Benchmark] = BENCHMARKS) -> str:
    """The whole of docs/BENCHMARKS.md from the reports in ``dirs`` (later ones win)."""
    sections = [section(b, dirs) for b in benchmarks]
    lines = [
        "# Benchmarks",
        "",
        f"Generated by `{PROG}` from the reports the benchmark programs write "
        f"({', '.join(f'`{d.as_posix()}/`' for d in dirs)}); do not edit by hand. To update a "
        f"section, run its command, then `{PROG}`. Each section names the command, the commit, "
        "the date and the machine's load that produced its tables (times were measured on that "
        "machine under that load; a `+` after a commit means the run had uncommitted changes). "
        "What the numbers mean and why the implementation is as it is: "
        "[DESIGN-NOTES.md](DESIGN-NOTES.md), [CAMPAIGN.md](CAMPAIGN.md).",
        "",
        "| benchmark | command | commit | date | 1-min load |",
        "|---|---|---|---|---:|",
        *(_index_row(b, prov) for b, (_, prov) in zip(benchmarks, sections, strict=True)),
    ]
    for text, _ in sections:
        lines += ["", *text]
    return "\n".join(lines) + "\n"


def build_parser() -> Parser:
    """The command line (``--help`` shows every default)."""
    p = Parser(prog=PROG, description=(__doc__ or "").split("\n\n")[0])
    p.add_argument(
        "--logs",
        type=Path,
        action="append",
        default=None,
        metavar="DIR",
        help=f"a report directory; repeat for several, a later one's report wins (default {LOGS})",
    )
    p.add_argument("--out", type=Path, default=OUT, help="the file to write")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point: 0 after writing, 2 for bad usage."""
    parser = build_parser()
    args = parser.parse_args(argv)
    dirs: list[Path] = args.logs or [LOGS]
    absent = [d for d in dirs if not d.is_dir()]
    if absent:
        parser.error(f"--logs {absent[0]}: no such directory")
    if args.out.is_dir():
        parser.error(f"--out {args.out}: is a directory")
    text = render(dirs)
    path = write_text(args.out, text)
    ran = sum(1 for b in BENCHMARKS if section(b, dirs)[1] is not None)
    print(f"wrote {path}: {ran} of {len(BENCHMARKS)} benchmarks have a report", file=sys.stdout)
    return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
