"""Writing a benchmark's report files (JSON and Markdown), parents created."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def write_json(path: Path, doc: dict[str, Any]) -> Path:
    """``doc`` as indented JSON (NaN refused: a missing value is ``null``); returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
    return path


def write_text(path: Path, text: str) -> Path:
    """``text`` to ``path``; returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path
