"""The paper's claims and the project's targets, computed from the benchmark's results.

The paper's claims (:func:`claims`), checked on its own tables (``source="paper"``) or on ours:
Bezier faster than the global method at all resolutions; under half its time in all but two
cases; Bezier time more than doubling at fine resolutions (< 5 deg) with four obstacles; global
time roughly quadratic in 1/resolution. The project's targets at 1 degree (:func:`targets`):
Bezier at most 1/10 of OMPL, the default global planner faster than OMPL, the paper's global
method under 5 ms. Every ratio is of medians measured in the same run.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sim.bench.paper.methods import OMPL_METHODS

FINE_RESOLUTIONS_DEG = 5  # the paper's "fine resolutions (<5 degrees)"


def finite_or_none(x: float) -> float | None:
    """``x`` as a float, None when it is not finite (JSON has no NaN)."""
    return float(x) if math.isfinite(x) else None


def ratio(num: float, den: float) -> float:
    """``num / den``, NaN unless both are finite and ``den > 0``."""
    return num / den if den > 0 and math.isfinite(num) and math.isfinite(den) else math.nan


def _ours(entry: dict[str, Any], method: str) -> float:
    """The median (s) of a method in a result entry, NaN when absent or failed in every run."""
    cell = entry["ours"].get(method)
    if cell is None or cell["successes"] == 0 or cell["median_s"] is None:
        return math.nan
    return float(cell["median_s"])


def ratios(entry: dict[str, Any]) -> dict[str, float | None]:
    """Our ratios of medians beside the paper's Global / Bezier."""
    b, gp, g, o = (_ours(entry, m) for m in ("bezier", "global_paper", "global", "ompl"))
    return {
        "paper_global_over_bezier": entry["paper"]["global_over_bezier"],
        "global_paper_over_bezier": finite_or_none(ratio(gp, b)),
        "ompl_over_bezier": finite_or_none(ratio(o, b)),
        "ompl_over_global": finite_or_none(ratio(o, g)),
    }


def _times(
    results: dict[str, Any], bez: str, glob: str, source: str
) -> dict[tuple[str, int], tuple[float, float]]:
    """``(scene, res) -> (bezier_s, global_s)`` for the paper's numbers or ours."""
    out = {}
    for name, per_res in results["scenes"].items():
        for res, entry in per_res.items():
            if source == "paper":
                out[name, int(res)] = (entry["paper"]["bezier_s"], entry["paper"]["global_s"])
            else:
                out[name, int(res)] = (_ours(entry, bez), _ours(entry, glob))
    return out


def _slope(res: Sequence[int], t: Sequence[float]) -> float:
    """Least-squares exponent p of ``t ~ (1 / res)^p`` (log-log fit)."""
    x, y = np.log(1.0 / np.asarray(res, float)), np.log(np.asarray(t, float))
    ok = np.isfinite(y)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(x[ok], y[ok], 1)[0])


def claims(results: dict[str, Any], source: str, bez: str = "bezier") -> list[dict[str, Any]]:
    """The paper's four claims, checked on its own tables (``source="paper"``) or on ours."""
    t = _times(results, bez, "global_paper", source)
    out: list[dict[str, Any]] = []
    faster = [k for k, (b, g) in t.items() if not b < g]
    out.append(
        {
            "claim": "Bezier faster than global at all resolutions",
            "holds": not faster,
            "detail": f"{len(t) - len(faster)}/{len(t)} cases faster"
            + (f"; not faster: {_cases(faster)}" if faster else ""),
        }
    )
    not_half = [k for k, (b, g) in t.items() if not b < 0.5 * g]
    out.append(
        {
            "claim": "Bezier under half the global time in all but two cases",
            "holds": len(not_half) <= 2,
            "detail": f"{len(not_half)} cases not under half"
            + (f": {_cases(not_half)}" if not_half else ""),
        }
    )
    fine = sorted({r for _, r in t if r < FINE_RESOLUTIONS_DEG})
    worst = math.inf
    for r in fine:
        for many in ("2a", "2b"):
            for one in ("1a", "1b"):
                if (many, r) in t and (one, r) in t:
                    worst = min(worst, ratio(t[many, r][0], t[one, r][0]))
    out.append(
        {
            "claim": "Bezier time more than doubles at fine resolutions (<5 deg) with 4 obstacles",
            "holds": bool(fine) and worst > 2 if math.isfinite(worst) else None,
            "detail": (
                f"smallest ratio Bezier(2a|2b) / Bezier(1a|1b) at {fine} deg: {worst:.2f}"
                if fine and math.isfinite(worst)
                else "no resolution < 5 deg in this run"
            ),
        }
    )
    slopes = {}
    for name in results["scenes"]:
        rs = sorted(r for s, r in t if s == name)
        slopes[name] = _slope(rs, [t[name, r][1] for r in rs])
    finite = [p for p in slopes.values() if math.isfinite(p)]
    out.append(
        {
            "claim": "global time roughly quadratic in 1/resolution (fit exponent in [1.6, 2.4])",
            "holds": bool(finite) and all(1.6 <= p <= 2.4 for p in finite) if finite else None,
            "detail": "exponents " + ", ".join(f"{k}: {p:.2f}" for k, p in slopes.items()),
        }
    )
    return out


def _cases(keys: list[tuple[str, int]]) -> str:
    return ", ".join(f"{s}@{r}" for s, r in sorted(keys))


def targets(results: dict[str, Any]) -> list[dict[str, Any]]:
    """The project's speed targets at 1 degree, with the measured ratios."""
    out: list[dict[str, Any]] = []
    scenes = results["scenes"]
    at1 = {name: per_res.get("1") for name, per_res in scenes.items()}
    if not all(at1.values()):
        return [{"target": "1-degree targets", "holds": None, "detail": "1 deg not in this run"}]

    def verdict(name: str, values: dict[str, float], ok: Callable[[float], bool]) -> None:
        finite = {k: v for k, v in values.items() if math.isfinite(v)}
        holds = len(finite) == len(values) and all(ok(v) for v in finite.values())
        detail = ", ".join(f"{k}: {v:.4g}" for k, v in values.items())
        out.append({"target": name, "holds": holds if finite else None, "detail": detail})

    b = {k: _ours(e, "bezier") for k, e in at1.items()}
    g = {k: _ours(e, "global") for k, e in at1.items()}
    gp = {k: _ours(e, "global_paper") for k, e in at1.items()}
    for method in OMPL_METHODS:
        if all(method in e["ours"] for e in at1.values()):
            o = {k: _ours(e, method) for k, e in at1.items()}
            verdict(
                f"Bezier at 1 deg <= 1/10 of {method} (ratio {method}/Bezier >= 10)",
                {k: ratio(o[k], b[k]) for k in at1},
                lambda r: r >= 10,
            )
            verdict(
                f"default global at 1 deg <= {method} (ratio {method}/global >= 1)",
                {k: ratio(o[k], g[k]) for k in at1},
                lambda r: r >= 1,
            )
    verdict(
        "paper's global at 1 deg under 5 ms (median, ms)",
        {k: 1e3 * v for k, v in gp.items()},
        lambda ms: ms < 5.0,
    )
    return out
