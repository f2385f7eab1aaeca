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

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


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
