"""Plots of the campaign benchmark (:mod:`sim.bench`); matplotlib is imported only here.

- :func:`plot_success`: success rate against obstacle speed, one panel per obstacle mode, one line
  per strategy (success pooled over the obstacle counts).
- :func:`plot_ticks`: the distribution of control tick times per strategy (empirical CDF, log
  time axis; for the replanning baselines, the ticks that planned).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_success(report: dict[str, Any], path: Path) -> Path:
    """Success rate (%) vs obstacle speed per strategy, one panel per mode; returns ``path``."""
    plt = _pyplot()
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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_ticks(records: Sequence[dict[str, Any]], strategies: Sequence[str], path: Path) -> Path:
    """Empirical CDF of the tick wall time (ms, log axis) per strategy; returns ``path``."""
    plt = _pyplot()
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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
