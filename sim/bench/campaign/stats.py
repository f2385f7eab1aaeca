"""The campaign's statistics: intervals for rates, paired tests between strategies, the sample size.

- :func:`wilson_interval`: the 95 % Wilson score interval of a success rate (Wilson, "Probable
  inference, the law of succession, and statistical inference", JASA 22, 1927; method 3 of
  Newcombe, "Two-sided confidence intervals for the single proportion: comparison of seven
  methods", Statistics in Medicine 17, 1998, whose Table II the tests reproduce).
- :func:`mcnemar_exact`: McNemar's exact test of two strategies on the same episodes: under the
  null hypothesis (equal success probabilities) each discordant pair is equally likely to favour
  either, so the two-sided p-value is the binomial test of ``b`` successes in ``b + c`` trials at
  1/2 (``scipy.stats.binomtest``; McNemar, Psychometrika 12, 1947; the exact form as in Fagerland,
  Lydersen & Laake, "The McNemar test for binary matched-pairs data", BMC Med Res Methodol 13,
  2013).
- :func:`paired`: the 2x2 table of two strategies over the episodes both ran, matched by seed and
  cell, with its p-value.
- :func:`best_of`: the best strategy of a cell, or a tie (rule below).
- :func:`mcnemar_power`, :func:`mcnemar_sample_size`: how many episodes a cell needs to tell two
  strategies apart (exact power by enumeration; Connor's normal approximation, "Sample size for
  testing differences in proportions for the paired-sample design", Biometrics 43, 1987).

The best-in-cell rule: the leader is the strategy with the most successes in the cell (the first
listed among equals). It is *best* when McNemar's exact p < :data:`ALPHA` against every other
strategy of the cell, on the same seeds; otherwise the cell is a *tie* between the leader and
every strategy it does not beat at that level. Requiring every pairwise test to reject is an
intersection-union test (Berger, "Multiparameter hypothesis testing and acceptance sampling",
Technometrics 24, 1982), so the claim "best" has level ALPHA without a multiplicity correction.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from scipy.stats import binom, binomtest, norm

from elastic.errors import InputError
from sim.bench.campaign.schema import episode_key

ALPHA = 0.05
"""Significance level of every test the campaign reports."""
Z95 = float(norm.ppf(0.975))
"""The standard normal's 97.5 % quantile, 1.959963984540054: a two-sided 95 % interval."""

Key = tuple[Any, ...]
"""What matches two strategies' episodes: ``(mode, count, speed, seed, arm)``
(:func:`sim.bench.campaign.schema.episode_key`)."""


def _count(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InputError(f"{name} must be an integer >= 0, got {value!r}")
    return value


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """``(lo, hi)``: the Wilson score interval of ``successes`` in ``n`` trials.

    The set of p whose score test does not reject, ``(p_hat - p)^2 <= z^2 p (1 - p) / n``:

        (k + z^2/2) / (n + z^2)  -+  z / (n + z^2) sqrt(k (n - k) / n + z^2 / 4)

    with ``k = successes``. At ``k = 0`` the lower end is 0 and at ``k = n`` the upper end is 1,
    exactly (where a Wald interval collapses to a point).

    Raises:
        InputError: ``n < 1``, or ``successes`` not in ``[0, n]``.
    """
    k, n = _count(successes, "successes"), _count(n, "n")
    if n < 1 or k > n:
        raise InputError(f"need 0 <= successes <= n and n >= 1, got {k} of {n}")
    z2 = z * z
    center = (k + z2 / 2) / (n + z2)
    half = z / (n + z2) * math.sqrt(k * (n - k) / n + z2 / 4)
    lo = 0.0 if k == 0 else max(0.0, center - half)
    hi = 1.0 if k == n else min(1.0, center + half)
    return lo, hi


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact p-value of McNemar's test for ``b`` and ``c`` discordant pairs.

    ``b``: pairs where the first strategy succeeded and the second failed; ``c``: the reverse.
    ``p = min(1, 2 P(X <= min(b, c)))`` with ``X ~ Bin(b + c, 1/2)``; 1 without discordant pairs.
    """
    b, c = _count(b, "b"), _count(c, "c")
    if b + c == 0:
        return 1.0
    return float(binomtest(b, b + c, 0.5).pvalue)


def paired(first: Mapping[Key, bool], second: Mapping[Key, bool]) -> dict[str, Any]:
    """The matched-pairs table of two strategies: success by episode key (``(mode, count, speed,
    seed)``), over the keys both ran.

    Returns ``{"pairs", "both", "first_only", "second_only", "neither", "p"}``, ``p`` from
    :func:`mcnemar_exact` on ``first_only`` and ``second_only``.
    """
    keys = [k for k in first if k in second]
    both = sum(1 for k in keys if first[k] and second[k])
    b = sum(1 for k in keys if first[k] and not second[k])
    c = sum(1 for k in keys if second[k] and not first[k])
    return {
        "pairs": len(keys),
        "both": both,
        "first_only": b,
        "second_only": c,
        "neither": len(keys) - both - b - c,
        "p": mcnemar_exact(b, c),
    }


def best_of(outcomes: Mapping[str, Mapping[Key, bool]], alpha: float = ALPHA) -> dict[str, Any]:
    """The best strategy of one cell, or a tie (the rule of the module docstring).

    Args:
        outcomes: strategy -> episode key -> success, for the strategies that ran in the cell.
        alpha: the significance level.

    Returns:
        ``{"leader", "best" (the leader or None; None for a strategy alone), "tie" (the leader
        and the strategies it does not beat, or [] when best), "p" (strategy -> McNemar p of
        the leader against it), "rival" (the strategy with the largest p, None alone),
        "episodes_needed"}``; leader None
        without strategies. ``episodes_needed`` plans the next campaign: the matched pairs that
        would give 80 % power to separate the leader from its rival if their discordant rates
        were those observed (:func:`mcnemar_sample_size`); None when they won equally often (no
        difference seen) or without a rival.
    """
    if not outcomes:
        return {"leader": None, "best": None, "tie": [], "p": {}, "rival": None,
                "episodes_needed": None}  # fmt: skip
    names = list(outcomes)
    leader = max(names, key=lambda s: (sum(outcomes[s].values()), -names.index(s)))
    tables = {s: paired(outcomes[leader], outcomes[s]) for s in names if s != leader}
    p = {s: t["p"] for s, t in tables.items()}
    beaten = bool(p) and all(v < alpha for v in p.values())  # alone, a strategy is not "best"
    tie = [] if beaten else [leader, *(s for s, v in p.items() if not v < alpha)]
    rival = max(p, key=lambda s: (p[s], -names.index(s)), default=None)
    needed = None
    if rival is not None:
        t = tables[rival]
        if t["first_only"] != t["second_only"]:
            pairs = t["pairs"]
            needed = mcnemar_sample_size(t["first_only"] / pairs, t["second_only"] / pairs, alpha)
    return {"leader": leader, "best": leader if beaten else None, "tie": tie, "p": p,
            "rival": rival, "episodes_needed": needed}  # fmt: skip


def mcnemar_power(n: int, p10: float, p01: float, alpha: float = ALPHA) -> float:
    """Exact power of :func:`mcnemar_exact` at level ``alpha`` with ``n`` matched pairs.

    ``p10`` (``p01``) is the probability that a pair is won by the first (second) strategy only.
    The number of discordant pairs is ``m ~ Bin(n, p10 + p01)``, and given m the first's wins are
    ``Bin(m, p10 / (p10 + p01))``; the power sums the probabilities of the outcomes the test
    rejects.
    """
    n = _count(n, "n")
    psi = p10 + p01
    if not (0 <= p10 <= 1 and 0 <= p01 <= 1 and psi <= 1):
        raise InputError(f"need p10, p01 >= 0 with p10 + p01 <= 1, got {p10!r}, {p01!r}")
    if psi == 0:
        return 0.0
    share = p10 / psi
    power = 0.0
    for m in range(1, n + 1):
        reject = [b for b in range(m + 1) if mcnemar_exact(b, m - b) < alpha]
        if reject:
            power += float(binom.pmf(m, n, psi)) * float(sum(binom.pmf(reject, m, share)))
    return power


def mcnemar_sample_size(p10: float, p01: float, alpha: float = ALPHA, power: float = 0.8) -> int:
    """Matched pairs for McNemar's test to reach ``power`` (Connor 1987, normal approximation):

        n = (z_{1-alpha/2} sqrt(psi) + z_{power} sqrt(psi - delta^2))^2 / delta^2

    with ``psi = p10 + p01`` and ``delta = p10 - p01``, rounded up. Check the result with
    :func:`mcnemar_power`: the exact test is conservative at small n.

    Raises:
        InputError: ``p10 == p01`` (no difference to detect) or probabilities out of range.
    """
    psi, delta = p10 + p01, p10 - p01
    if not (0 <= p10 <= 1 and 0 <= p01 <= 1 and psi <= 1) or delta == 0:
        raise InputError(f"need p10 != p01, both >= 0, p10 + p01 <= 1; got {p10!r}, {p01!r}")
    za, zb = float(norm.ppf(1 - alpha / 2)), float(norm.ppf(power))
    return math.ceil((za * math.sqrt(psi) + zb * math.sqrt(psi - delta**2)) ** 2 / delta**2)


def rate_with_interval(successes: int, n: int) -> dict[str, Any]:
    """``{"success_rate", "success_ci": [lo, hi]}`` of ``successes`` in ``n`` (None for n = 0)."""
    if n == 0:
        return {"success_rate": None, "success_ci": None}
    lo, hi = wilson_interval(successes, n)
    return {"success_rate": successes / n, "success_ci": [lo, hi]}


def keyed(records: Sequence[Mapping[str, Any]]) -> dict[Key, bool]:
    """Success by episode key (:data:`Key`) of one strategy's records."""
    return {episode_key(r): bool(r["success"]) for r in records}
