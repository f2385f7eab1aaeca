"""The evasion search (elastic.control.evasion): directions, repulsion, scores over the horizons,
ranking.

Scores are checked against an independent evaluation: each sample time through
``Scene.predict(t)`` and ``Scene.clearance`` one configuration at a time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastic.control import evasion
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.params import ReplannerParams
from elastic.strip.forces import evasion_direction

ARM = PlanarArm((10.0, 7.0))
PARK = np.array([np.pi / 2, np.pi / 4])
DT = 0.02
P = ReplannerParams()


def _closing_scene() -> Scene:
    """A disc heading at the forearm at PARK (2 units/s), 1 unit away, and a still polygon."""
    elbow, tip = ARM.fk(PARK)[1:]
    mid = 0.5 * (elbow + tip)
    normal = np.array([-(tip - elbow)[1], (tip - elbow)[0]]) / 7.0
    square = [(14.0, -2.0), (16.0, -2.0), (16.0, 0.0), (14.0, 0.0)]
    return Scene([Circle(mid + 2.0 * normal, 1.0, -2.0 * normal), Polygon(square)])


def _clearance_at(scene: Scene, q: np.ndarray, t: float) -> float:
    return float(scene.predict(t).clearance(ARM, q))


def _short_times(dt: float, p: ReplannerParams) -> np.ndarray:
    k = min(max(1, math.ceil(p.evade_horizon / dt - 1e-9)), p.max_score_samples)
    return np.linspace(dt, max(dt, p.evade_horizon), k)


# ----------------------------------------------------------------------------- directions
def test_directions_are_every_nonzero_unit_step_up_to_the_combined_limit() -> None:
    d2 = evasion.directions(2, 3)
    assert d2.shape == (8, 2)
    assert len({tuple(r) for r in d2}) == 8 and np.all(np.isin(d2, (-1.0, 0.0, 1.0)))
    assert np.all(np.abs(d2).max(axis=1) == 1)
    assert evasion.directions(3, 3).shape == (26, 3)
    for n, combined in ((4, 3), (2, 0), (2, 1)):
        d = evasion.directions(n, combined)
        np.testing.assert_array_equal(d, np.concatenate((np.eye(n), -np.eye(n))))


def test_threshold_has_hysteresis() -> None:
    assert evasion.threshold(P, False) == P.evade_distance
    assert evasion.threshold(P, True) == P.resume_factor * P.evade_distance


# ----------------------------------------------------------------------------- repulsion
def test_repulsion_is_the_khatib_direction_at_the_influence_distance() -> None:
    scene = _closing_scene()
    g = evasion.repulsion(ARM, scene, PARK, DT, P)
    d_infl = P.evade_distance + scene.max_speed * P.evade_horizon + 1e-9
    np.testing.assert_allclose(
        g, evasion_direction(ARM, PARK, scene.distances(ARM, PARK, DT), d_infl), rtol=1e-9
    )
    assert np.any(g != 0)
    # The compiled witnesses' suffix sums against the numpy reference's point Jacobians, near
    # both obstacles (the polygon's pairs included).
    rng = np.random.default_rng(11)
    for q in PARK + rng.uniform(-0.6, 0.6, (40, 2)):
        want = evasion_direction(ARM, q, scene.distances(ARM, q, DT), d_infl)
        got = evasion.repulsion(ARM, scene, q, DT, P)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    # A small step along it increases the clearance against the obstacles at +dt.
    step = 1e-4 * g / np.linalg.norm(g)
    assert _clearance_at(scene, PARK + step, DT) > _clearance_at(scene, PARK, DT)
    assert np.all(evasion.repulsion(ARM, Scene(), PARK, DT, P) == 0)


def test_repulsion_kept_only_for_the_same_question() -> None:
    """The last answer is reused for the same scene, arm, params, q0 and dt only: another scene
    (even with the same obstacles), another q0 or dt is computed again."""
    scene = _closing_scene()
    g = evasion.repulsion(ARM, scene, PARK, DT, P)
    assert evasion.repulsion(ARM, scene, PARK.copy(), DT, P) is g
    assert not g.flags.writeable
    moved = Scene([Circle((0.0, 14.0), 1.0, (0.0, -3.0))])
    want = evasion_direction(
        ARM, PARK, moved.distances(ARM, PARK, DT),
        P.evade_distance + moved.max_speed * P.evade_horizon + 1e-9,
    )  # fmt: skip
    assert not np.allclose(want, g)
    np.testing.assert_allclose(evasion.repulsion(ARM, moved, PARK, DT, P), want, rtol=1e-9)
    assert evasion.repulsion(ARM, scene, PARK + 0.1, DT, P) is not g
    assert evasion.repulsion(ARM, scene, PARK, 2 * DT, P) is not g
    assert np.array_equal(evasion.repulsion(ARM, scene, PARK, DT, P), g)


# ----------------------------------------------------------------------------- scores
def test_scores_are_the_min_predicted_clearance_with_the_velocity_kept() -> None:
    scene = _closing_scene()
    rng = np.random.default_rng(3)
    targets = PARK + rng.uniform(-DT, DT, (5, 2))
    got = evasion.scores(ARM, scene, PARK, targets, DT, P)
    t = _short_times(DT, P)
    assert len(t) == P.max_score_samples and t[-1] == pytest.approx(P.evade_horizon)
    for target, score in zip(targets, got, strict=True):
        v = (target - PARK) / DT
        want = min(_clearance_at(scene, PARK + v * s, s) for s in t)
        assert score == pytest.approx(want, abs=1e-9)
    assert np.all(evasion.scores(ARM, Scene(), PARK, targets, DT, P) == np.inf)


def test_escape_value_is_the_best_of_keep_and_stop_over_the_escape_horizon() -> None:
    """Against a per-time evaluation of each option (keep the velocity; stop after each stop)."""
    scene = Scene(
        [Circle(c, 1.0, v) for c, v in [((-12.0, 14.0), (1.5, -0.5)), ((3, 16), (-1, -1))]]
    )
    rng = np.random.default_rng(5)
    targets = np.vstack((PARK, PARK + rng.uniform(-DT, DT, (6, 2))))
    score, escape = evasion.escape_scores(ARM, scene, PARK, targets, DT, P)
    np.testing.assert_allclose(score, evasion.scores(ARM, scene, PARK, targets, DT, P))
    t_short = _short_times(DT, P)
    h = max(DT, P.evade_horizon)
    t = np.concatenate((t_short, np.linspace(h, P.escape_horizon, P.escape_samples + 1)[1:]))
    assert t[-1] == pytest.approx(P.escape_horizon)
    cap = P.resume_factor * P.evade_distance + scene.max_speed * P.escape_horizon
    for target, value in zip(targets, escape, strict=True):
        v = (target - PARK) / DT
        options = [min(_clearance_at(scene, PARK + v * s, s) for s in t)]
        for stop in P.escape_stops:
            options.append(min(_clearance_at(scene, PARK + v * min(s, stop), s) for s in t))
        want = max(options)
        if want < cap:  # above the cap the kernel may report the cap's bound instead
            assert value == pytest.approx(want, abs=1e-9)
        else:
            assert value >= cap - 1e-9
    inf_score, inf_escape = evasion.escape_scores(ARM, Scene(), PARK, targets, DT, P)
    assert np.all(inf_score == np.inf) and np.all(inf_escape == np.inf)


def test_danger_only_when_obstacles_close_in() -> None:
    closing = _closing_scene()
    rho0 = float(closing.clearance(ARM, PARK))
    assert evasion.in_danger(ARM, closing, PARK, DT, rho0, P, evading=False)
    still = Scene([Circle(o.center, o.radius) for o in closing.obstacles[:1]])
    assert not evasion.in_danger(ARM, still, PARK, DT, rho0, P, evading=False)
    receding = Scene([Circle(o.center, o.radius, -o.velocity) for o in closing.obstacles[:1]])
    rho = float(receding.clearance(ARM, PARK))
    assert not evasion.in_danger(ARM, receding, PARK, DT, rho, P, evading=False)


def test_a_step_is_losing_when_kept_it_falls_below_the_threshold_and_the_clearance_now() -> None:
    """A still disc 0.6 from the forearm at PARK: holding keeps 0.6 (not losing), the elbow step
    toward it loses (its kept clearance, evaluated at every sample time, falls below 0.75 and
    0.6), the step away gains; an empty scene loses nothing."""
    elbow, tip = ARM.fk(PARK)[1:]
    mid = 0.5 * (elbow + tip)
    normal = np.array([-(tip - elbow)[1], (tip - elbow)[0]]) / 7.0
    scene = Scene([Circle(mid + 1.6 * normal, 1.0)])
    rho0 = float(scene.clearance(ARM, PARK))
    assert rho0 == pytest.approx(0.6)
    limit = P.max_joint_speed * DT
    kept = {}
    for sign in (-1.0, 1.0):
        q = PARK + np.array([0.0, sign * limit])
        v = (q - PARK) / DT
        kept[sign] = min(_clearance_at(scene, PARK + v * t, t) for t in _short_times(DT, P))
        want = kept[sign] < P.evade_distance and kept[sign] < rho0
        assert evasion.losing(ARM, scene, PARK, q, DT, rho0, P) == want
    assert sorted(k < rho0 for k in kept.values()) == [False, True]  # one toward, one away
    assert not evasion.losing(ARM, scene, PARK, PARK.copy(), DT, rho0, P)
    assert not evasion.losing(ARM, Scene(), PARK, PARK + limit, DT, rho0, P)


# ----------------------------------------------------------------------------- candidates, order
def test_candidates_respect_the_speed_limit_and_their_layout() -> None:
    scene = _closing_scene()
    limit = P.max_joint_speed * DT
    step = PARK + np.array([limit, 0.0])
    keep = np.array([-3 * limit, 0.5 * limit])
    cands, kinds = evasion.candidates(ARM, scene, PARK, DT, P, step, "follow", keep)
    np.testing.assert_array_equal(cands[0], step)
    assert kinds[0] == "follow" and kinds[-1] == "keep" and kinds.count("hold") == 1
    assert kinds[1:-2] == ["evade"] * (1 + 8)  # the repulsive direction and the 8 joint motions
    np.testing.assert_allclose(cands[-1], PARK + np.array([-limit, 0.5 * limit]))
    assert np.all(np.abs(cands - PARK).max(axis=1) <= limit * (1 + 1e-12))
    np.testing.assert_array_equal(cands[kinds.index("hold")], PARK)
    held, kinds_h = evasion.candidates(ARM, scene, PARK, DT, P, PARK.copy(), "hold")
    assert kinds_h.count("hold") == 1 and "keep" not in kinds_h and len(held) == len(cands) - 2


def test_ranking_known_answers() -> None:
    kinds = ["follow", "evade", "evade", "keep"]
    escape = np.array([0.2, 0.9, 0.5, 0.85])
    # The preferred motion scores above the threshold: it goes first, the rest by escape value.
    assert evasion.ranking(np.array([1.0, 0, 0, 0]), escape, kinds, 0.75, 0.1) == [0, 1, 3, 2]
    # Below it: the last dodge is kept within keep_tolerance of the best...
    assert evasion.ranking(np.zeros(4), escape, kinds, 0.75, 0.1) == [3, 1, 2, 0]
    # ...but not when another is clearly better.
    assert evasion.ranking(np.zeros(4), escape, kinds, 0.75, 0.01) == [1, 3, 2, 0]
    # Ties keep the candidates' order.
    assert evasion.ranking(np.zeros(3), np.ones(3), kinds[:3], 0.75, 0.1) == [0, 1, 2]


def test_evasion_order_ranks_a_dodge_before_holding_when_an_obstacle_comes() -> None:
    scene = _closing_scene()
    cands, kinds, order = evasion.evasion_order(ARM, scene, PARK, DT, P, PARK.copy(), "hold", None)
    assert sorted(order) == list(range(len(kinds)))
    _, escape = evasion.escape_scores(ARM, scene, PARK, cands, DT, P)
    assert kinds[order[0]] == "evade"
    assert escape[order[0]] > escape[kinds.index("hold")]
