"""The README's promises: its library example runs and ends at the goal, its test command is the
one ``.ci/run`` runs, and every file it links to exists."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import numpy as np

from bezier.paper import GOAL

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _blocks(language: str) -> list[str]:
    """The README's fenced code blocks in ``language``, in order."""
    return re.findall(rf"^```{language}\n(.*?)^```$", README, flags=re.MULTILINE | re.DOTALL)


def test_the_library_example_reaches_the_goal_exactly_as_given() -> None:
    (example,) = _blocks("python")  # the only Python block: the one a user copies
    namespace: dict = {"__name__": "readme_example"}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(example, "README.md", "exec"), namespace)
    assert namespace["replanner"].done
    assert np.array_equal(namespace["q"], GOAL)  # the goal as given, not a turn away
    assert namespace["tick"] < 999  # done inside the loop, not by running out of ticks
    events = namespace["events"]
    assert events["goal_reached"] == 1 and events["plan"] >= 1
    assert events["goal_occupied"] >= 1  # the falling disc does cover the goal, as the text says
    (line,) = out.getvalue().splitlines()
    assert re.fullmatch(r"after \d+\.\d\d s at the goal: True; \{.*\}", line)


def test_the_test_command_is_the_one_ci_runs() -> None:
    command = 'pip install -e ".[test,bench]" && python -m pytest'
    ci_header = (ROOT / ".ci" / "run").read_text().splitlines()[:3]
    assert f"#   {command}" in ci_header
    bash = _blocks("bash")
    assert any(block.strip().endswith(command) for block in bash)
    assert any(block.strip().endswith("python -m sim.dynamic --obstacles moving") for block in bash)


def test_every_linked_file_exists() -> None:
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", README)
    assert "docs/moving.png" in links and "docs/BENCHMARKS.md" in links
    assert [link for link in links if not (ROOT / link).is_file()] == []
