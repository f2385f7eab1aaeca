"""The compiled shortcut, the batched start and goal links and the trusted resample each give
what their per-row references give (GlobalPlanner's overhead cuts, issue 19): the same rows, the
same links, the same trajectories."""

from __future__ import annotations

from contextlib import nullcontext

import numpy as np
import pytest

from elastic import jit
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners.grid_graph import connections, links, window
from elastic.planners.segments import SegmentChecker, shortcut, shortcut_reference
from elastic.planners.trajectory import Trajectory


def _scene(rng: np.random.Generator) -> Scene:
    obstacles: list[Circle | Polygon] = [
        Circle(tuple(rng.uniform(-15, 15, 2)), float(rng.uniform(0.5, 3.0))) for _ in range(3)
    ]
    c = rng.uniform(-12, 12, 2)
    obstacles.append(
        Polygon([tuple(c), tuple(c + np.array([3.0, 0.0])), tuple(c + np.array([1.0, 2.5]))])
    )
    return Scene(obstacles)


@pytest.mark.skipif(not jit.available(), reason="numba is not installed")
def test_the_compiled_shortcut_keeps_the_reference_rows() -> None:
    """Random walks (repeated rows included) of 1-3 link arms, with and without a margin."""
    shortened = 0
    for seed in range(120):
        rng = np.random.default_rng(seed)
        n = 1 + seed % 3
        arm = PlanarArm((10.0, 7.0, 4.0)[:n])
        k = int(rng.integers(2, 90))
        rows = np.cumsum(rng.normal(0.0, 0.03, (k, n)), axis=0) + rng.uniform(-3, 3, n)
        if k > 6:
            rows[3:6] = rows[3]
        check = SegmentChecker(arm, _scene(rng), float(rng.uniform(0.0, 0.5)))
        assert check.geo is not None
        fast, ref = shortcut(check, rows), shortcut_reference(check, rows)
        assert fast.shape == ref.shape and np.array_equal(fast, ref)
        shortened += len(fast) < k
    assert 20 < shortened < 120  # both outcomes met


@pytest.mark.parametrize("kernels", ["compiled", "numpy"])
def test_batched_links_equal_one_connection_search_per_point(kernels: str) -> None:
    """``links`` (one batch) against ``connections`` per point and one direct line per goal."""
    arm = PlanarArm((10.0, 7.0))
    met = set()
    with jit.reference_only() if kernels == "numpy" else nullcontext():
        for seed in range(30):
            rng = np.random.default_rng(seed)
            scene, margin = _scene(rng), 0.1 * (seed % 3)
            check = SegmentChecker(arm, scene, margin)
            start = rng.uniform(-3, 3, 2)
            goals = [rng.uniform(-3, 3, 2) for _ in range(1 + seed % 3)]
            win = window(arm, start, goals, 72)
            ends = check.rho(np.vstack((start, *goals)))

            def vertex_rho(ids, win=win, check=check):
                return check.rho(win.configs(ids))

            got = links(win, start, goals, ends, vertex_rho, check.free)
            s_ids, s_len = connections(start, float(ends[0]), win, vertex_rho, check.free)
            np.testing.assert_array_equal(got.start_ids, s_ids)
            np.testing.assert_array_equal(got.start_len, s_len)
            for g, goal in enumerate(goals):
                ids, lens = connections(goal, float(ends[g + 1]), win, vertex_rho, check.free)
                mine = got.conn_goal == g
                np.testing.assert_array_equal(got.conn_ids[mine], ids)
                np.testing.assert_array_equal(got.conn_len[mine], lens)
                ok = check.free(start, goal[None], ends[:1], ends[g + 1 : g + 2])[0]
                want = float(np.linalg.norm(goal - start)) if ok else np.inf
                assert got.direct[g] == want
                met.add(bool(ok))
            met.add(len(got.start_ids) == 16)
    assert met == {True, False}


def _resample_reference(q: np.ndarray, t: np.ndarray | None, step: float) -> tuple:
    """Trajectory.resample's rows and times built per segment."""
    dq = np.diff(q, axis=0)
    parts = np.maximum(1.0, np.ceil(np.max(np.abs(dq), axis=1) / step - 1e-12)).astype(int)
    seg = np.repeat(np.arange(len(dq)), parts)
    frac = np.concatenate([np.arange(p) / p for p in parts])
    new_q = np.vstack((q[seg] + frac[:, None] * dq[seg], q[-1:]))
    new_t = None if t is None else np.append(t[seg] + frac * np.diff(t)[seg], t[-1])
    return new_q, new_t


def test_resample_equals_the_per_segment_construction_and_stays_read_only() -> None:
    rng = np.random.default_rng(5)
    for trial in range(40):
        q = np.cumsum(rng.normal(0.0, 0.3, (int(rng.integers(2, 12)), 3)), axis=0)
        t = np.cumsum(rng.uniform(0.0, 1.0, len(q))) if trial % 2 else None
        step = float(rng.uniform(0.01, 0.5))
        out = Trajectory(q, t).resample(step)
        want_q, want_t = _resample_reference(q, t, step)
        np.testing.assert_array_equal(out.configs, want_q)
        if t is None:
            assert out.times is None
        else:
            assert out.times is not None
            np.testing.assert_array_equal(out.times, want_t)
            assert not out.times.flags.writeable
        assert not out.configs.flags.writeable
        assert out.max_step <= step + 1e-12
