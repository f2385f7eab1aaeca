"""Every benchmark's figures; matplotlib (the ``bench`` extra) is imported here only, lazily.

- Campaign (``python -m sim.bench``): :func:`plot_campaign_success` (success rate against obstacle
  speed, one panel per obstacle mode, one line per strategy, pooled over the obstacle counts) and
  :func:`plot_campaign_ticks` (empirical CDF of the control tick's wall time per strategy; for the
  replanning baselines, the ticks that planned).
- Paper (``python -m sim.bench.paper``): :func:`plot_paper_times` (planning time against
  resolution beside the paper's Tables 1a-2b) and :func:`plot_paper_scenes` (the workspaces, like
  the paper's Figures 4 and 5, with the arm at PARK and GOAL and the trajectories found).
- Tick (``python -m sim.bench.tick``): :func:`plot_tick_costs` (strip and replanner tick cost
  against nodes, and from-scratch planners against obstacles).

Each function takes its benchmark's JSON document (and, where noted, labels), saves a PNG at
``path`` and returns ``path``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bezier import paper
from elastic.geometry.scene import Circle, Polygon, Scene


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the non-interactive Agg backend.

    Raises:
        ImportError: matplotlib is missing (the message names the extra).
    """
    try:
        import matplotlib
    except ImportError as exc:
        raise ImportError('plots need matplotlib: pip install -e ".[bench]"') from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path | str, dpi: int = 110) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    pyplot().close(fig)
    return out


# ---------------------------------------------------------------------------------------------
# The campaign


def plot_campaign_success(report: dict[str, Any], path: Path | str) -> Path:
    """Success rate (%) vs obstacle speed per strategy, one panel per mode."""
    plt = pyplot()
    rows = report["rows"]
    modes = list(dict.fromkeys(r["mode"] for r in rows))
    names = list(report["strategies"])
    fig, axes = plt.subplots(1, len(modes), figsize=(4.5 * len(modes), 3.6), squeeze=False)
    for ax, mode in zip(axes[0], modes, strict=True):
        for name in names:
            mine = [r for r in rows if r["strategy"] == name and r["mode"] == mode]
            speeds = sorted({r["speed"] for r in mine})
            rate = [
                100
                * sum(r["successes"] for r in mine if r["speed"] == v)
                / max(1, sum(r["episodes"] for r in mine if r["speed"] == v))
                for v in speeds
            ]
            ax.plot(speeds, rate, marker="o", label=name)
        ax.set_title(f"{mode} (all obstacle counts)")
        ax.set_xlabel("obstacle speed (units/s)")
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success rate (%)")
    axes[0][-1].legend(fontsize=8, loc="lower left")
    return _save(fig, path)


def plot_campaign_ticks(
    records: Sequence[dict[str, Any]], strategies: Sequence[str], path: Path | str
) -> Path:
    """Empirical CDF of the tick wall time (ms, log axis) per strategy."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.0))
    for name in strategies:
        ms = np.sort([x for r in records if r["strategy"] == name for x in r["tick_ms"]])
        if len(ms) == 0:
            continue
        ax.plot(np.maximum(ms, 1e-3), np.arange(1, len(ms) + 1) / len(ms), label=name)
    ax.set_xscale("log")
    ax.set_xlabel("tick wall time (ms; replanning baselines: planning ticks)")
    ax.set_ylabel("fraction of ticks")
    ax.axhline(0.99, color="grey", lw=0.8, ls=":")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return _save(fig, path)


# ---------------------------------------------------------------------------------------------
# The paper's tables and figures

_PAPER_STYLE: dict[str, dict[str, Any]] = {
    "bezier": {"color": "tab:blue", "marker": "o"},
    "bezier_paper": {"color": "tab:cyan", "marker": "v"},
    "global_paper": {"color": "tab:red", "marker": "s"},
    "global": {"color": "tab:orange", "marker": "D"},
    "ompl": {"color": "tab:purple", "marker": "^"},
    "ompl_bitstar": {"color": "tab:pink", "marker": "x"},
}


def plot_paper_times(results: dict[str, Any], path: Path | str, labels: Mapping[str, str]) -> Path:
    """Time (s, log scale) against resolution (deg), one panel per scenario, ours beside the
    paper's; ``labels`` name the methods."""
    plt = pyplot()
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
            ax.plot(
                res, t, "-", label=labels.get(method, method), ms=4, **_PAPER_STYLE.get(method, {})
            )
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
    return _save(fig, path, dpi=120)


def _draw_obstacles(ax: Any, scene: Scene) -> None:
    plt = pyplot()
    for ob in scene.obstacles:
        if isinstance(ob, Circle):
            ax.add_patch(plt.Circle(tuple(ob.center), ob.radius, color="0.3", zorder=3))
        elif isinstance(ob, Polygon):
            ax.add_patch(plt.Polygon(ob.vertices, closed=True, color="0.3", zorder=3))


def _draw_arm(ax: Any, q: np.ndarray, **kw: Any) -> None:
    joints = paper.ARM.fk(q)
    ax.plot(joints[:, 0], joints[:, 1], "-o", solid_capstyle="round", **kw)


def plot_paper_scenes(
    raw: dict[str, dict[int, dict[str, Any]]], path: Path | str, labels: Mapping[str, str]
) -> Path:
    """The workspaces with PARK, GOAL and the trajectories found at each scene's finest resolution.

    ``raw[scene][res][method]`` are :class:`sim.bench.paper.Cell` (with ``.trajectory``);
    ``labels`` name the methods.
    """
    plt = pyplot()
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
            color = _PAPER_STYLE[method]["color"]
            for k in np.linspace(0, len(q) - 1, min(len(q), 7)).astype(int)[1:-1]:
                _draw_arm(ax, q[k], color=color, alpha=0.15, lw=1.5, ms=2)
            ee = paper.ARM.end_effector(q)
            ls = "--" if method.endswith("paper") else "-"
            ax.plot(
                ee[:, 0],
                ee[:, 1],
                ls,
                color=color,
                lw=1.6,
                label=labels.get(method, method),
                zorder=4,
            )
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
    return _save(fig, path, dpi=120)


# ---------------------------------------------------------------------------------------------
# The tick cost


def plot_tick_costs(
    results: dict[str, Any],
    path: Path | str,
    labels: Mapping[str, str],
    pooled: Sequence[dict[str, Any]],
    limit_us: float,
) -> Path:
    """Strip and replanner p50 (solid) and p99 (dashed) against mean node count, one colour per
    M, log-log, with the ``limit_us`` line; and the ``pooled`` from-scratch planners (rows of
    ``obstacles``, ``kind``, ``p50_ms``) against M beside ``Replanner.step`` p50 per N."""
    plt = pyplot()
    cfg = results["config"]
    fig, axes = plt.subplots(1, 3, figsize=(17, 5))
    cmap = plt.get_cmap("viridis")
    obstacles = cfg["obstacles"]
    for ax, what in zip(axes[:2], ("strip", "replanner"), strict=True):
        for i, m in enumerate(obstacles):
            color = cmap(i / max(1, len(obstacles) - 1))
            cells = [c for c in results["cells"].values() if c["obstacles"] == m]
            x = [c[what]["mean_nodes"] or np.nan for c in cells]
            ax.plot(x, [c[what]["p50_us"] for c in cells], "o-", color=color, label=f"M={m} p50")
            ax.plot(x, [c[what]["p99_us"] for c in cells], "--", color=color, alpha=0.6)
        ax.axhline(limit_us, color="red", lw=0.8, ls=":", label=f"{limit_us / 1e3:g} ms")
        ax.set(xscale="log", yscale="log", xlabel="mean nodes", ylabel="us per call")
        ax.set_title(f"{labels[what]} (p50 solid, p99 dashed)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    ax = axes[2]
    kinds = [k for k in labels if any(r["kind"] == k for r in pooled)]  # labels' order
    for kind, marker in zip(kinds, "osD^v<>", strict=False):
        pts = [(r["obstacles"], r["p50_ms"]) for r in pooled if r["kind"] == kind]
        ax.plot(*zip(*pts, strict=True), marker=marker, label=labels.get(kind, kind))
    for n in cfg["nodes"]:
        pts = [
            (c["obstacles"], c["replanner"]["p50_us"] / 1e3)
            for c in results["cells"].values()
            if c["nodes"] == n
        ]
        ax.plot(*zip(*pts, strict=True), ":", color="gray", alpha=0.7)
    ax.plot([], [], ":", color="gray", label=f"{labels['replanner']} p50 (each N)")
    ax.set(xscale="log", yscale="log", xlabel="obstacles M", ylabel="ms per call")
    ax.set_title(f"from-scratch replanning vs {labels['replanner']} (p50)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle(
        f"sim.bench.tick: dt {cfg['dt_s'] * 1e3:g} ms, {cfg['ticks']} ticks/cell, "
        f"{results['machine']['cpu']}",
        fontsize=9,
    )
    return _save(fig, path)
