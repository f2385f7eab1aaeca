"""The paper benchmark's report: a table per scenario (the paper's times beside ours), the
claims, the targets, the failures and notes, as plain text or Markdown."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from sim.bench.paper.methods import LABELS
from sim.bench.report import (
    CLAIM_MARKS,
    TARGET_MARKS,
    format_markdown,
    format_plain,
    machine_line,
    verdict,
)


def _fmt_ms(x: float | None) -> str:
    if x is None or not math.isfinite(x):
        return "-"
    return f"{1e3 * x:.3f}" if x < 0.01 else f"{1e3 * x:.2f}" if x < 1 else f"{1e3 * x:.0f}"


def _fmt_ratio(x: float | None) -> str:
    if x is None or not math.isfinite(x):
        return "-"
    return f"{x:.3g}"


def cell_text(entry: dict[str, Any], method: str) -> str:
    """A cell's median in ms, ``FAIL`` when every run failed, ``(k/r)`` when some did."""
    cell = entry["ours"].get(method)
    if cell is None:
        return "n/a"
    if cell["successes"] == 0:
        return "FAIL"
    text = _fmt_ms(cell["median_s"])
    return (
        text
        if cell["successes"] == cell["runs"]
        else f"{text} ({cell['successes']}/{cell['runs']})"
    )


def scene_table(
    name: str, per_res: dict[str, Any], methods: Sequence[str]
) -> tuple[list[str], list[list[str]]]:
    """Header and rows of one scenario's table (paper's times in s, ours in ms)."""
    head = ["res deg", "paper Bez s", "paper Glob s", "paper G/B"]
    head += [f"{m} ms" for m in methods]
    head += ["Gpaper/B", "ompl/B", "ompl/G"]
    rows = []
    for res, entry in per_res.items():
        p, r = entry["paper"], entry["ratios"]
        row = [
            res,
            f"{p['bezier_s']:.4f}",
            f"{p['global_s']:.4f}",
            f"{p['global_over_bezier']:.1f}",
        ]
        row += [cell_text(entry, m) for m in methods]
        row += [
            _fmt_ratio(r["global_paper_over_bezier"]),
            _fmt_ratio(r["ompl_over_bezier"]),
            _fmt_ratio(r["ompl_over_global"]),
        ]
        rows.append(row)
    return head, rows


def _intro(results: dict[str, Any], markdown: bool) -> list[str]:
    cfg = results["config"]
    if not markdown:
        return [
            f"Paper: mean of 5 runs, s. Ours: median {cfg['clock']} time of {cfg['repeats']} runs,"
            " ms; FAIL = every run failed, (k/r) = k of r succeeded.",
            "",
        ]
    return [
        "# The paper's Tables 1a-2b, reproduced",
        "",
        f"Command: `{cfg['command']}`",
        "",
        machine_line(results["machine"]),
        "",
        f"Paper: {results['paper']['platform']}.",
        "",
        f"Ours: median {cfg['clock']} time of {cfg['repeats']} runs per cell, methods "
        "interleaved; ms. `FAIL` = every run raised PlanningError or broke the planner contract;"
        " `(k/r)` = k of r runs succeeded. Methods: "
        + "; ".join(f"`{k}` {LABELS[k]}" for k in cfg["methods"])
        + ".",
        "",
    ]


def _verdicts(results: dict[str, Any], markdown: bool) -> list[str]:
    h = "## " if markdown else ""
    out: list[str] = []
    for title, key, items, marks in (
        ("The paper's claims on its own tables", "claim", results["claims"]["paper"], CLAIM_MARKS),
        (
            "The paper's claims on our data (Bezier ours vs global paper method)",
            "claim",
            results["claims"]["ours"],
            CLAIM_MARKS,
        ),
        (
            "The same with the paper's Bezier variant",
            "claim",
            results["claims"]["ours_paper_variant"],
            CLAIM_MARKS,
        ),
        ("Targets", "target", results["targets"], TARGET_MARKS),
    ):
        lines = [verdict(it["holds"], it[key], it["detail"], marks) for it in items]
        out += [f"{h}{title}", "", *_bullets(lines, markdown), ""]
    return out


def _bullets(lines: Sequence[str], markdown: bool) -> list[str]:
    return [f"- {x}" for x in lines] if markdown else list(lines)


def report_text(results: dict[str, Any], markdown: bool) -> str:
    """The whole report: tables per scenario, claims, targets, failures and notes."""
    fmt = format_markdown if markdown else format_plain
    h = "## " if markdown else ""
    out = _intro(results, markdown)
    for name, per_res in results["scenes"].items():
        head, rows = scene_table(name, per_res, results["config"]["methods"])
        out += [f"{h}Table {name}", "", fmt(head, rows), ""]
    out += _verdicts(results, markdown)
    errors = _error_summary(results)
    if errors:
        out += [f"{h}Failures", "", *_bullets(errors, markdown), ""]
    if results.get("notes"):
        out += [f"{h}Notes", "", *_bullets(results["notes"], markdown), ""]
    return "\n".join(out)


def _error_summary(results: dict[str, Any]) -> list[str]:
    lines = []
    for name, per_res in results["scenes"].items():
        for res, entry in per_res.items():
            for method, cell in entry["ours"].items():
                for err in cell["errors"]:
                    lines.append(f"{name} @ {res} deg, {method}: {err}")
    return lines
