"""The campaign's statistics (:mod:`sim.bench.campaign.stats`) against known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastic.errors import InputError
from sim.bench.campaign.stats import (
    Z95,
    best_of,
    mcnemar_exact,
    mcnemar_power,
    mcnemar_sample_size,
    paired,
    wilson_interval,
)

# Newcombe, "Two-sided confidence intervals for the single proportion: comparison of seven
# methods", Statistics in Medicine 17 (1998) 857-872, Table II, method 3 (Wilson score, no
# continuity correction), to the 4 decimals printed there.
NEWCOMBE_TABLE_II = [
    ((81, 263), (0.2553, 0.3662)),
    ((15, 148), (0.0624, 0.1605)),
    ((0, 20), (0.0000, 0.1611)),
    ((1, 29), (0.0061, 0.1718)),
]


@pytest.mark.parametrize(("kn", "published"), NEWCOMBE_TABLE_II)
def test_wilson_interval_matches_newcombes_table(kn: tuple[int, int], published: tuple) -> None:
    lo, hi = wilson_interval(*kn)
    assert round(lo, 4) == published[0] and round(hi, 4) == published[1]


def test_wilson_interval_is_where_the_score_test_stops_rejecting() -> None:
    """Independent derivation: the ends solve ``(k/n - p)^2 = z^2 p (1 - p) / n`` (a quadratic in
    p, solved by numpy.roots), and the score statistic is z exactly there."""
    for k, n in [(3, 7), (12, 48), (47, 48), (100, 1000)]:
        ph = k / n
        a, b, c = 1 + Z95**2 / n, -(2 * ph + Z95**2 / n), ph**2
        roots = np.sort(np.roots([a, b, c]).real)
        assert wilson_interval(k, n) == pytest.approx(tuple(roots), abs=1e-12)
        for p in roots:
            assert abs(ph - p) / math.sqrt(p * (1 - p) / n) == pytest.approx(Z95)


def test_wilson_interval_edges_zero_and_all_successes() -> None:
    for n in (1, 2, 5, 48, 1000):
        lo0, hi0 = wilson_interval(0, n)
        lon, hin = wilson_interval(n, n)
        assert lo0 == 0.0 and hin == 1.0
        # Symmetry k <-> n - k, and the closed form of the far end at k = 0: z^2 / (n + z^2).
        assert hi0 == pytest.approx(Z95**2 / (n + Z95**2))
        assert lon == pytest.approx(1.0 - hi0)
    lo, hi = wilson_interval(0, 1)
    assert 0.0 == lo < hi < 1.0  # one failure does not prove the rate is 0
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)


def test_wilson_interval_refuses_impossible_counts() -> None:
    for k, n in [(0, 0), (3, 2), (-1, 5), (1.5, 3), (True, 3)]:
        with pytest.raises(InputError):
            wilson_interval(k, n)  # type: ignore[arg-type]


def _two_sided_exact(b: int, c: int) -> float:
    """McNemar's exact p from binomial coefficients (independent of scipy)."""
    m, k = b + c, min(b, c)
    return min(1.0, 2 * sum(math.comb(m, i) for i in range(k + 1)) / 2**m)


def test_mcnemar_exact_known_values() -> None:
    assert mcnemar_exact(1, 9) == pytest.approx(22 / 1024)  # 2 (1 + 10) / 2^10
    assert mcnemar_exact(9, 1) == mcnemar_exact(1, 9)
    assert mcnemar_exact(0, 5) == pytest.approx(2 / 32)  # five discordant pairs one way: p 1/16
    assert mcnemar_exact(0, 6) == pytest.approx(2 / 64) and mcnemar_exact(0, 6) < 0.05
    assert mcnemar_exact(0, 0) == 1.0 and mcnemar_exact(4, 4) == 1.0
    for b in range(0, 15):
        for c in range(0, 15):
            assert mcnemar_exact(b, c) == pytest.approx(_two_sided_exact(b, c), rel=1e-12)


def test_paired_counts_the_matched_table() -> None:
    first = {("moving", 2, 1.0, s): s % 2 == 0 for s in range(10)}  # 0, 2, 4, 6, 8 succeed
    second = {("moving", 2, 1.0, s): s < 3 for s in range(12)}  # 0, 1, 2 (10, 11 unmatched)
    t = paired(first, second)
    assert t == {
        "pairs": 10,
        "both": 2,  # 0, 2
        "first_only": 3,  # 4, 6, 8
        "second_only": 1,  # 1
        "neither": 4,  # 3, 5, 7, 9
        "p": pytest.approx(_two_sided_exact(3, 1)),
    }


def _cell(wins: dict[str, set[int]], n: int) -> dict[str, dict]:
    return {s: {("m", 1, 1.0, i): i in w for i in range(n)} for s, w in wins.items()}


def test_best_of_claims_best_only_when_every_rival_is_beaten() -> None:
    # a solves all 10, b solves 3, c solves 4 (subsets of a's): p = 2^-6 and 2^-5 < 0.05.
    out = best_of(_cell({"a": set(range(10)), "b": {0, 1, 2}, "c": {0, 1, 2, 3}}, 10))
    assert out["leader"] == "a" and out["best"] == "a" and out["tie"] == []
    assert out["p"]["b"] == pytest.approx(2 / 2**7) and out["p"]["c"] == pytest.approx(2 / 2**6)
    assert out["rival"] == "c"  # the hardest to beat: a won 6 of 10 pairs against it, 7 vs b
    assert out["episodes_needed"] == mcnemar_sample_size(0.6, 0.0)
    # c now solves 6: a's 4 discordant pairs give p = 1/8, so a ties with c (not with b).
    out = best_of(_cell({"a": set(range(10)), "b": {0, 1, 2}, "c": set(range(6))}, 10))
    assert out["best"] is None and out["tie"] == ["a", "c"]
    # Equal successes: the first listed leads, and the cell is a tie.
    out = best_of(_cell({"a": {0, 1}, "b": {2, 3}}, 4))
    assert out["leader"] == "a" and out["tie"] == ["a", "b"] and out["p"]["b"] == 1.0
    assert out["rival"] == "b" and out["episodes_needed"] is None  # no difference seen
    assert best_of({})["leader"] is None
    alone = best_of(_cell({"a": {0}}, 3))
    assert alone["best"] is None and alone["tie"] == ["a"]
    assert alone["rival"] is None and alone["episodes_needed"] is None


def test_mcnemar_power_against_simulation() -> None:
    """The exact power equals the rejection rate of simulated matched pairs (seeded)."""
    rng = np.random.default_rng(7)
    n, p10, p01, trials = 30, 0.3, 0.05, 4000
    cells = rng.multinomial(n, [p10, p01, 1 - p10 - p01], size=trials)
    rejected = np.mean([mcnemar_exact(int(b), int(c)) < 0.05 for b, c, _ in cells])
    exact = mcnemar_power(n, p10, p01)
    se = math.sqrt(exact * (1 - exact) / trials)
    assert abs(rejected - exact) < 4 * se
    assert mcnemar_power(n, 0.2, 0.2) < 0.05  # the test keeps its level under the null
    assert mcnemar_power(n, 0.0, 0.0) == 0.0


def test_mcnemar_sample_size_reaches_about_the_power_asked() -> None:
    for p10, p01 in [(0.3, 0.05), (0.25, 0.1), (0.15, 0.0)]:
        n = mcnemar_sample_size(p10, p01)
        # Connor's approximation: the exact test's power near 0.8 there (it is conservative).
        assert 0.7 < mcnemar_power(n, p10, p01) < 0.9
        assert mcnemar_power(2 * n, p10, p01) > mcnemar_power(n, p10, p01)
    # Connor (1987)'s formula by hand for psi = 0.35, delta = 0.25.
    za, zb = 1.959963984540054, 0.8416212335729143
    by_hand = (za * math.sqrt(0.35) + zb * math.sqrt(0.35 - 0.0625)) ** 2 / 0.0625
    assert mcnemar_sample_size(0.3, 0.05) == math.ceil(by_hand)
    with pytest.raises(InputError):
        mcnemar_sample_size(0.1, 0.1)
