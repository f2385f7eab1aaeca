"""The flat layout's module paths keep working for a release, each with a DeprecationWarning that
names the new path, and give the very objects of the new modules."""

from __future__ import annotations

import importlib
import importlib.util
import subprocess
import sys

import pytest

import elastic
from elastic.compat import MOVED


@pytest.mark.parametrize("old", sorted(MOVED))
def test_an_old_path_warns_and_gives_the_new_modules_objects(old: str) -> None:
    """In a fresh interpreter (so the old module is not yet imported): the import warns once,
    naming the new path, and every public name is the new module's own object."""
    new = MOVED[old]
    script = f"""
import warnings, importlib
import elastic
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    old = importlib.import_module({old!r})
new = importlib.import_module({new!r})
kinds = [w.category.__name__ for w in caught]
assert kinds == ["DeprecationWarning"], kinds
assert {new!r} in str(caught[0].message), caught[0].message
names = [k for k in vars(new) if not k.startswith("__")]
assert names and all(getattr(old, k) is getattr(new, k) for k in names)
print("ok")
"""
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def test_from_import_of_an_old_path_gives_the_public_class() -> None:
    with pytest.warns(DeprecationWarning):
        module = importlib.import_module("elastic.replanner")
    assert module.Replanner is elastic.Replanner


def test_the_new_layout_imports_without_a_deprecation_warning() -> None:
    script = "import warnings; warnings.simplefilter('error'); import elastic, bezier, sim.dynamic"
    out = subprocess.run([sys.executable, "-W", "error", "-c", script], capture_output=True)
    assert out.returncode == 0, out.stderr.decode()


def test_every_old_path_names_a_module_that_exists() -> None:
    for new in MOVED.values():
        assert importlib.util.find_spec(new) is not None, new
