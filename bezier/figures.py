"""Figures of the paper benchmark (matplotlib, the optional ``bench`` extra, imported lazily).

- :func:`plot_times`: planning time against resolution (log y), one panel per scenario, ours
  beside the paper's Tables 1a-2b.
- :func:`plot_scenes`: the four workspaces (the paper's Figures 4 and 5) with the arm at PARK and
  GOAL, the obstacles, and the end-effector paths of the Bezier and global trajectories, with a
  few faint arm poses.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bezier import paper
from elastic.scene import Circle, Polygon, Scene

_STYLE: dict[str, dict[str, Any]] = {
    "bezier": {"color": "tab:blue", "marker": "o"},
    "bezier_paper": {"color": "tab:cyan", "marker": "v"},
    "global_paper": {"color": "tab:red", "marker": "s"},
    "global": {"color": "tab:orange", "marker": "D"},
    "ompl": {"color": "tab:purple", "marker": "^"},
    "ompl_cert": {"color": "tab:pink", "marker": "x"},
}


def _pyplot() -> Any:
    """matplotlib.pyplot on the non-interactive Agg backend."""
    try:
        import matplotlib
    except ImportError as exc:
        raise ImportError("plots need matplotlib: pip install .[bench]") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_times(results: dict[str, Any], path: Path | str) -> Path:
    """Time (s, log scale) against resolution (deg): one panel per scenario; returns ``path``."""
    from bezier.bench import LABELS

    plt = _pyplot()
    names = list(results["scenes"])
    cols = min(2, len(names))
    rows = (len(names) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(6 * cols, 4.2 * rows), squeeze=False)
    for ax, name in zip(axes.flat, names, strict=False):
        per_res = results["scenes"][name]
        res = np.array([int(r) for r in per_res], float)
        pb = [per_res[r]["paper"]["bezier_s"] for r in per_res]
        pg = [per_res[r]["paper"]["global_s"] for r in per_res]
        ax.plot(res, pb, "--", color="tab:blue", alpha=0.6, label="paper Bezier (Matlab, P4)")
        ax.plot(res, pg, "--", color="tab:red", alpha=0.6, label="paper global (Matlab, P4)")
        for method in results["config"]["methods"]:
            t = [
                np.nan
                if per_res[r]["ours"][method]["successes"] == 0
                else per_res[r]["ours"][method]["median_s"]
                for r in per_res
            ]
            ax.plot(res, t, "-", label=LABELS.get(method, method), ms=4, **_STYLE.get(method, {}))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(res, [str(int(r)) for r in res], fontsize=7)
        ax.minorticks_off()
        ax.set_xlabel("trajectory resolution (deg)")
        ax.set_ylabel("planning time (s)")
        ax.set_title(f"Table {name}")
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, loc="best")
    cfg = results["config"]
    fig.suptitle(
        f"Planning time vs resolution: ours median {cfg.get('clock', 'wall')} time of "
        f"{cfg['repeats']} runs (this machine), paper mean of 5 (Pentium IV, Matlab)"
    )
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def _draw_obstacles(ax: Any, scene: Scene) -> None:
    import matplotlib.patches as mpatches

    for ob in scene.obstacles:
        if isinstance(ob, Circle):
            ax.add_patch(mpatches.Circle(tuple(ob.center), ob.radius, color="0.3", zorder=3))
        elif isinstance(ob, Polygon):
            ax.add_patch(mpatches.Polygon(ob.vertices, closed=True, color="0.3", zorder=3))


def _draw_arm(ax: Any, q: np.ndarray, **kw: Any) -> None:
    joints = paper.ARM.fk(q)
    ax.plot(joints[:, 0], joints[:, 1], "-o", solid_capstyle="round", **kw)


def plot_scenes(raw: dict[str, dict[int, dict[str, Any]]], path: Path | str) -> Path:
    """The workspaces with PARK, GOAL and the trajectories found at each scene's finest resolution.

    ``raw[scene][res][method]`` are :class:`bezier.bench.Cell` (with ``.trajectory``).
    """
    from bezier.bench import LABELS

    plt = _pyplot()
    names = list(raw)
    cols = min(2, len(names))
    rows = (len(names) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5.5 * cols, 5.5 * rows), squeeze=False)
    reach = float(np.sum(paper.ARM.lengths))
    inner = float(abs(paper.ARM.lengths[0] - paper.ARM.lengths[1]))
    theta = np.linspace(0, 2 * np.pi, 200)
    for ax, name in zip(axes.flat, names, strict=False):
        res = min(raw[name])
        cells = raw[name][res]
        for r, style in ((reach, "--"), (inner, ":")):
            ax.plot(r * np.cos(theta), r * np.sin(theta), style, color="0.75", lw=0.8)
        _draw_obstacles(ax, paper.SCENARIOS[name])
        for method in ("global", "global_paper", "bezier", "bezier_paper"):
            cell = cells.get(method)
            if cell is None or cell.trajectory is None:
                continue
            q = cell.trajectory.configs
            color = _STYLE[method]["color"]
            for k in np.linspace(0, len(q) - 1, min(len(q), 7)).astype(int)[1:-1]:
                _draw_arm(ax, q[k], color=color, alpha=0.15, lw=1.5, ms=2)
            ee = paper.ARM.end_effector(q)
            ls = "--" if method.endswith("paper") else "-"
            ax.plot(ee[:, 0], ee[:, 1], ls, color=color, lw=1.6, label=LABELS[method], zorder=4)
        _draw_arm(ax, paper.PARK, color="black", lw=3, ms=4, label="PARK", zorder=5)
        _draw_arm(ax, paper.GOAL, color="tab:green", lw=3, ms=4, label="GOAL", zorder=5)
        ax.set_aspect("equal")
        ax.set_xlim(-reach - 1, reach + 1)
        ax.set_ylim(-reach - 1, reach + 1)
        ax.set_title(f"Scenario {name} (trajectories at {res} deg)")
        ax.grid(True, alpha=0.2)
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
