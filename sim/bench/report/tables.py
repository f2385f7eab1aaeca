"""Plain-text and Markdown tables, and the one-line verdicts of targets and claims."""

from __future__ import annotations

from collections.abc import Mapping

TARGET_MARKS: Mapping[bool | None, str] = {True: "MET", False: "MISSED", None: "n/a"}
"""How a target's ``holds`` (True, False, or None when not measurable) is written."""

CLAIM_MARKS: Mapping[bool | None, str] = {True: "HOLDS", False: "FAILS", None: "n/a"}
"""How a claim's ``holds`` is written (the paper's claims, checked on its tables or ours)."""


def format_plain(head: list[str], rows: list[list[str]]) -> str:
    """An aligned plain-text table: a header, a rule, the rows (every cell right-aligned)."""
    widths = [
        max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)
    ]
    lines = ["  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(lines)


def format_markdown(head: list[str], rows: list[list[str]]) -> str:
    """A GitHub Markdown table with right-aligned columns."""
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---:" for _ in head) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def verdict(
    holds: bool | None, name: str, detail: str, marks: Mapping[bool | None, str] = TARGET_MARKS
) -> str:
    """``"[MET] name: detail"`` (or ``MISSED``, ``n/a``; ``marks`` chooses the words)."""
    return f"[{marks[holds]}] {name}: {detail}"
