"""Plain-text and Markdown tables for the benchmark reports (bezier.bench, elastic.bench)."""

from __future__ import annotations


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
