"""The module paths of the flat layout (before the subpackages), kept for one release.

``import elastic.arm`` (or ``from elastic.scene import Scene``) still works: a meta-path finder
gives a module whose names are those of the new module (the same objects), and warns with a
:class:`DeprecationWarning` naming the new path. The public names themselves are re-exported from
:mod:`elastic` and are not deprecated.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types
import warnings
from collections.abc import Sequence
from typing import Any

__all__ = ["MOVED", "install"]

MOVED: dict[str, str] = {
    "elastic.angles": "elastic.geometry.angles",
    "elastic.arm": "elastic.geometry.arm",
    "elastic.scene": "elastic.geometry.scene",
    "elastic.paths": "elastic.geometry.paths",
    "elastic.packed": "elastic.geometry.packed",
    "elastic.clearance": "elastic.geometry.clearance",
    "elastic.clearance_compiled": "elastic.geometry.clearance_compiled",
    "elastic.self_collision": "elastic.geometry.self_collision",
    "elastic.trajectory": "elastic.planners.trajectory",
    "elastic.certify": "elastic.planners.certify",
    "elastic.cspace": "elastic.planners.global_planner",
    "elastic.cspace_grid": "elastic.planners.cspace_grid",
    "elastic.cspace_chain": "elastic.planners.cspace_chain",
    "elastic.grid_search": "elastic.planners.grid_search",
    "elastic.grid_astar": "elastic.planners.grid_astar",
    "elastic.grid_nd": "elastic.planners.grid_graph",
    "elastic.grid_nd_astar": "elastic.planners.grid_astar",
    "elastic.rrt": "elastic.planners.rrt",
    "elastic.ompl_planner": "elastic.planners.ompl_planner",
    "elastic.ompl_check": "elastic.planners.ompl_check",
    "elastic.strip_task": "elastic.strip.task_consistent",
    "elastic.bubbles": "elastic.strip.bubbles",
    "elastic.forces": "elastic.strip.forces",
    "elastic.status": "elastic.strip.status",
    "elastic.replanner": "elastic.control.replanner",
    "elastic.command": "elastic.control.command",
    "elastic.evasion": "elastic.control.evasion",
    "elastic.motion": "elastic.control.motion",
    "elastic.plan_worker": "elastic.control.plan_worker",
    "elastic.planning": "elastic.control.planning",
    "elastic.events": "elastic.control.events",
    "elastic._jit": "elastic.jit",
    "elastic._validate": "elastic.validate",
}
"""Old module path -> the module that holds its code now."""


class _Alias(importlib.abc.Loader):
    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType | None:
        return None

    def exec_module(self, module: types.ModuleType) -> None:
        warnings.warn(
            f"{module.__name__} is deprecated: import {self.new} (or the name from elastic)",
            DeprecationWarning,
            stacklevel=2,
        )
        target = importlib.import_module(self.new)
        for key, value in vars(target).items():
            if not key.startswith("__"):
                setattr(module, key, value)

        def __getattr__(name: str) -> Any:
            return getattr(target, name)

        module.__getattr__ = __getattr__  # type: ignore[method-assign]


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: types.ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Alias(new))


_FINDER = _Finder()


def install() -> None:
    """Put the finder first on :data:`sys.meta_path` (once)."""
    if _FINDER not in sys.meta_path:
        sys.meta_path.insert(0, _FINDER)
