"""An independent, dense collision oracle for planar arms among circles and convex polygons.

Nothing here uses ``elastic.geometry.primitives``, ``Scene.distances`` or ``Scene.clearance``; it
only reads
the obstacles' public attributes (``center``, ``radius``, ``vertices``, ``velocity``, and a
path's knots ``path.times``, ``path.offsets``, interpolated here by ``np.interp``) and the arm's
``lengths`` and ``link_radius``. The check is brute force:

1. the piecewise-linear joint-space path is interpolated so no joint moves more than
   ``joint_step`` (rad) between samples; time stamps, when given, are interpolated linearly, and
   then samples are also close enough in time that no obstacle moves more than ``point_step``;
2. joint positions come from this module's own forward kinematics,
   ``theta_i = q_0 + ... + q_i``, ``o_{i+1} = o_i + l_i (cos theta_i, sin theta_i)``;
3. points are sampled along each link centreline at most ``point_step`` (length units) apart;
4. each point's signed distance to each obstacle is computed directly: ``|p - c| - r`` for discs;
   for convex polygons ``max_e n_e . (p - v_e)`` inside (half-plane tests, outward normals ``n_e``)
   and the distance to the nearest edge segment outside; the link radius is subtracted.

A sample collides when some point is strictly closer than ``link_radius`` to an obstacle
(``|p - c| < r + link_radius``; inside a polygon inflated by ``link_radius``).

Accuracy: a sampled clearance is never below the true one. It exceeds it by at most
``point_step / 2`` (the gap between link samples) plus, along a path, half the most any arm point
or obstacle moves between samples: ``joint_step * sum_k R_k / 2`` (the bubble bound, R_k the
reach beyond joint k) plus ``point_step / 2`` for moving obstacles. For overlapping shapes the
oracle's negative value is the deepest sampled point's depth, not the separating-axis penetration
depth that ``elastic`` reports for polygons.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

DEFAULT_JOINT_STEP = float(np.radians(0.2))
DEFAULT_POINT_STEP = 0.05
_CHUNK_ELEMENTS = 2_000_000  # rough cap on the (samples x points x obstacles x edges) work array


class Collision(NamedTuple):
    """Where a dense check first found the arm touching an obstacle.

    Attributes:
        segment: index j of the path segment ``q_j -> q_{j+1}`` (the row index for a 1-row path).
        fraction: position along that segment in [0, 1].
        config: ``(n,)`` the colliding configuration.
        time: its interpolated time (None when the path is untimed).
        link: index of the colliding link.
        obstacle: index of the obstacle in ``scene.obstacles``.
        point: ``(2,)`` the sampled link point inside the (inflated) obstacle.
        distance: that point's signed distance minus the link radius (< 0).
    """

    segment: int
    fraction: float
    config: NDArray
    time: float | None
    link: int
    obstacle: int
    point: NDArray
    distance: float


def forward_kinematics(lengths: ArrayLike, q: ArrayLike) -> NDArray:
    """Joint positions ``(..., n+1, 2)`` of a planar arm with relative joint angles ``(..., n)``."""
    lengths = np.asarray(lengths, dtype=float)
    q = np.asarray(q, dtype=float)
    theta = np.cumsum(q, axis=-1)
    steps = np.stack((lengths * np.cos(theta), lengths * np.sin(theta)), axis=-1)
    base = np.zeros((*q.shape[:-1], 1, 2))
    return np.concatenate((base, np.cumsum(steps, axis=-2)), axis=-2)


def densify(
    configs: ArrayLike,
    times: ArrayLike | None = None,
    joint_step: float = DEFAULT_JOINT_STEP,
    time_step: float | None = None,
) -> tuple[NDArray, NDArray | None, NDArray, NDArray]:
    """Interpolate a path so no joint moves more than ``joint_step`` between samples.

    With ``times`` and ``time_step`` samples are also at most ``time_step`` apart in time.

    Returns ``(q (S, n), t (S,) or None, segment (S,), fraction (S,))``; every original row is a
    sample and the last row has segment ``N - 2`` and fraction 1 (segment 0, fraction 0 if N = 1).
    """
    q = np.atleast_2d(np.asarray(configs, dtype=float))
    t = None if times is None else np.asarray(times, dtype=float).reshape(len(q))
    if len(q) == 1:
        return q.copy(), None if t is None else t.copy(), np.zeros(1, int), np.zeros(1)
    dq = np.diff(q, axis=0)
    parts = np.maximum(1, np.ceil(np.max(np.abs(dq), axis=1) / joint_step)).astype(int)
    if t is not None and time_step is not None:
        parts = np.maximum(parts, np.ceil(np.abs(np.diff(t)) / time_step).astype(int))
    seg = np.repeat(np.arange(len(dq)), parts)
    starts = np.repeat(np.cumsum(parts) - parts, parts)
    frac = (np.arange(seg.size) - starts) / np.repeat(parts, parts)
    q_dense = np.vstack((q[seg] + frac[:, None] * dq[seg], q[-1:]))
    t_dense = None
    if t is not None:
        t_dense = np.append(t[seg] + frac * np.diff(t)[seg], t[-1])
    seg = np.append(seg, len(dq) - 1)
    frac = np.append(frac, 1.0)
    return q_dense, t_dense, seg, frac


def _link_samples(lengths: NDArray, point_step: float) -> tuple[NDArray, NDArray]:
    """``(link (K,), s (K,))``: link index and fraction of every sampled centreline point."""
    counts = np.ceil(lengths / point_step).astype(int) + 1
    link = np.repeat(np.arange(lengths.size), counts)
    s = np.concatenate([np.linspace(0.0, 1.0, c) for c in counts])
    return link, s


def _points(lengths: NDArray, q: NDArray, link: NDArray, s: NDArray) -> NDArray:
    """``(S, K, 2)`` world positions of the sampled link points for configurations ``q (S, n)``."""
    joints = forward_kinematics(lengths, q)
    a, b = joints[:, link, :], joints[:, link + 1, :]
    return a + s[None, :, None] * (b - a)


def _point_disc(points: NDArray, centers: NDArray, radii: NDArray) -> NDArray:
    """``(S, K, M)`` signed distances; points ``(S, K, 2)``, centres ``(S or 1, M, 2)``."""
    dx = points[:, :, None, 0] - centers[:, None, :, 0]
    dy = points[:, :, None, 1] - centers[:, None, :, 1]
    return np.sqrt(dx * dx + dy * dy) - radii


def _point_polygon(p: NDArray, v0: NDArray, edges: tuple[NDArray, ...]) -> NDArray:
    """``(C,)`` signed distances from points ``p (C, 2)`` to convex CCW polygons.

    ``v0 (C, V, 2)`` are the vertices; ``edges = (ex, ey, nx, ny, inv_len2, valid)``, each
    ``(C, V)``, the edge vectors ``v_{e+1} - v_e``, their outward unit normals, ``1 / |e|^2`` and
    the mask of real edges (polygons are padded by repeating their first vertex). Inside (every
    half-plane value negative) the distance is ``max_e n_e . (p - v_e)``, minus the distance to
    the nearest edge line; outside it is the distance to the nearest edge segment.
    """
    ex, ey, nx, ny, inv_len2, valid = edges
    wx, wy = p[:, 0, None] - v0[..., 0], p[:, 1, None] - v0[..., 1]  # (C, V)
    t = np.clip((wx * ex + wy * ey) * inv_len2, 0.0, 1.0)
    fx, fy = wx - t * ex, wy - t * ey
    edge_dist = np.where(valid, np.sqrt(fx * fx + fy * fy), np.inf)
    plane = np.where(valid, wx * nx + wy * ny, -np.inf)
    depth = np.max(plane, axis=-1)
    return np.where(depth < 0, depth, np.min(edge_dist, axis=-1))


class _Obstacles:
    """The scene's obstacles as arrays, split into discs and polygons (with original indices)."""

    def __init__(self, scene: Any) -> None:
        obs = tuple(scene.obstacles)
        self.m = len(obs)
        self.disc_idx = np.array(
            [i for i, o in enumerate(obs) if hasattr(o, "radius") and not hasattr(o, "vertices")],
            dtype=int,
        )
        self.poly_idx = np.array([i for i, o in enumerate(obs) if hasattr(o, "vertices")], int)
        self.centers = np.array([obs[i].center for i in self.disc_idx], float).reshape(-1, 2)
        self.radii = np.array([obs[i].radius for i in self.disc_idx], float)
        vmax = max((len(obs[i].vertices) for i in self.poly_idx), default=3)
        self.verts = np.zeros((len(self.poly_idx), vmax, 2))
        self.valid = np.zeros((len(self.poly_idx), vmax), bool)
        for j, i in enumerate(self.poly_idx):
            v = np.asarray(obs[i].vertices, dtype=float)
            if _shoelace(v) < 0:
                v = v[::-1]
            self.verts[j, : len(v)] = v
            self.verts[j, len(v) :] = v[0]
            self.valid[j, : len(v)] = True
        self.disc_obs = [obs[i] for i in self.disc_idx]
        self.poly_obs = [obs[i] for i in self.poly_idx]
        ex = np.roll(self.verts[..., 0], -1, axis=-1) - self.verts[..., 0]
        ey = np.roll(self.verts[..., 1], -1, axis=-1) - self.verts[..., 1]
        elen = np.maximum(np.hypot(ex, ey), 1e-150)
        # Outward unit normal of a CCW edge (ex, ey) is (ey, -ex) / |e|.
        self.edges = (ex, ey, ey / elen, -ex / elen, 1.0 / elen**2, self.valid)

    def distances(self, points: NDArray, t: NDArray | None, below: float | None = None) -> NDArray:
        """``(S, K, M)`` signed point-obstacle distances (obstacles at ``c + v t``).

        Polygon distances are exact wherever they can attain the minimum over the K points, or,
        with ``below``, wherever they can be less than ``below``; elsewhere they are ``+inf``.
        """
        out = np.empty((*points.shape[:2], self.m))
        if self.disc_idx.size:
            c = self.centers[None]
            if t is not None:
                c = c + _displacements(self.disc_obs, t)
            out[..., self.disc_idx] = _point_disc(points, c, self.radii)
        if self.poly_idx.size:
            v = self.verts[None]
            if t is not None:
                v = v + _displacements(self.poly_obs, t)[:, :, None, :]
            out[..., self.poly_idx] = self._polygon_min_candidates(points, v, below)
        return out

    def _polygon_min_candidates(
        self, points: NDArray, verts: NDArray, below: float | None
    ) -> NDArray:
        """``(S, K, Mp)`` point-polygon distances, exact wherever they can be the minimum over K.

        With ``c`` a vertex mean (inside the polygon) and ``R`` the largest vertex distance from
        it, ``|p - c| - R <= d(p) <= |p - c|``; points whose lower bound exceeds the smallest upper
        bound over K cannot attain the minimum and are left as ``+inf``.
        """
        c = np.sum(verts * self.valid[..., None], axis=-2) / self.valid.sum(axis=-1)[:, None]
        rad = np.max(np.linalg.norm(verts - c[..., None, :], axis=-1) * self.valid, axis=-1)
        dx = points[:, :, None, 0] - c[:, None, :, 0]
        dy = points[:, :, None, 1] - c[:, None, :, 1]
        dc = np.sqrt(dx * dx + dy * dy)  # (S, K, Mp)
        bound = np.min(dc, axis=1, keepdims=True) if below is None else below
        cand = dc - rad[..., None, :] <= bound
        out = np.full(dc.shape, np.inf)
        si, ki, mi = np.nonzero(cand)
        v = np.broadcast_to(verts, (points.shape[0], *verts.shape[1:]))[si, mi]  # (C, V, 2)
        edges = tuple(x[mi] for x in self.edges)
        out[si, ki, mi] = _point_polygon(points[si, ki], v, edges)
        return out


def _shoelace(v: NDArray) -> float:
    return 0.5 * float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))


def _sample_clearances(
    arm: Any,
    obstacles: _Obstacles,
    q: NDArray,
    t: NDArray | None,
    point_step: float,
    stop_at_collision: bool,
) -> tuple[NDArray, NDArray, NDArray]:
    """Per-sample ``(clearance (S,), argmin point (S,), argmin obstacle (S,))``.

    With ``stop_at_collision`` only collisions are looked for: non-negative clearances may be
    reported as ``+inf``, and the chunks after the first colliding one are skipped.
    """
    lengths = np.asarray(arm.lengths, dtype=float)
    link, s = _link_samples(lengths, point_step)
    n_s = len(q)
    clear = np.full(n_s, np.inf)
    arg_p = np.zeros(n_s, int)
    arg_o = np.zeros(n_s, int)
    if obstacles.m == 0 or n_s == 0:
        return clear, arg_p, arg_o
    per_sample = link.size * obstacles.m * max(obstacles.verts.shape[1], 1) * 4
    chunk = max(1, _CHUNK_ELEMENTS // per_sample)
    for lo in range(0, n_s, chunk):
        hi = min(n_s, lo + chunk)
        pts = _points(lengths, q[lo:hi], link, s)
        below = arm.link_radius if stop_at_collision else None
        d = obstacles.distances(pts, None if t is None else t[lo:hi], below) - arm.link_radius
        flat = d.reshape(hi - lo, -1)
        k = np.argmin(flat, axis=1)
        clear[lo:hi] = flat[np.arange(hi - lo), k]
        arg_p[lo:hi], arg_o[lo:hi] = np.divmod(k, obstacles.m)
        if stop_at_collision and np.any(clear[lo:hi] < 0):
            break
    return clear, arg_p, arg_o


def _displacements(obs: list[Any], t: NDArray) -> NDArray:
    """``(S, M, 2)``: each obstacle's displacement at times ``t (S,)``: ``v t``, or along its
    path's knots (``np.interp``), straight on with the end segments' slopes outside them."""
    out = np.empty((len(t), len(obs), 2))
    for j, o in enumerate(obs):
        path = getattr(o, "path", None)
        if path is None:
            out[:, j] = t[:, None] * np.asarray(o.velocity, dtype=float)
            continue
        knots, off = np.asarray(path.times, float), np.asarray(path.offsets, float)
        for k in range(2):
            first = (off[1, k] - off[0, k]) / (knots[1] - knots[0])
            last = (off[-1, k] - off[-2, k]) / (knots[-1] - knots[-2])
            inner = np.interp(t, knots, off[:, k])
            inner = np.where(t < knots[0], off[0, k] + first * (t - knots[0]), inner)
            out[:, j, k] = np.where(t > knots[-1], off[-1, k] + last * (t - knots[-1]), inner)
    return out


def _speed(o: Any) -> float:
    """An obstacle's largest speed: ``|v|``, or its path's fastest segment."""
    path = getattr(o, "path", None)
    if path is None:
        return float(np.hypot(*o.velocity))
    step = np.diff(np.asarray(path.offsets, float), axis=0)
    return float((np.hypot(step[:, 0], step[:, 1]) / np.diff(path.times)).max())


def _time_step(scene: Any, point_step: float) -> float | None:
    """The time in which the fastest obstacle moves ``point_step`` (None for a static scene)."""
    vmax = max((_speed(o) for o in scene.obstacles), default=0.0)
    return point_step / vmax if vmax > 0 else None


def first_collision(
    arm: Any,
    scene: Any,
    configs: ArrayLike,
    times: ArrayLike | None = None,
    joint_step: float = DEFAULT_JOINT_STEP,
    point_step: float = DEFAULT_POINT_STEP,
) -> Collision | None:
    """The first colliding sample along the densely interpolated path, or ``None``."""
    obstacles = _Obstacles(scene)
    q, t, seg, frac = densify(configs, times, joint_step, _time_step(scene, point_step))
    clear, arg_p, arg_o = _sample_clearances(arm, obstacles, q, t, point_step, True)
    hits = np.flatnonzero(clear < 0)
    if hits.size == 0:
        return None
    i = int(hits[0])
    lengths = np.asarray(arm.lengths, dtype=float)
    link, s = _link_samples(lengths, point_step)
    point = _points(lengths, q[i : i + 1], link, s)[0, arg_p[i]]
    return Collision(
        segment=int(seg[i]),
        fraction=float(frac[i]),
        config=q[i].copy(),
        time=None if t is None else float(t[i]),
        link=int(link[arg_p[i]]),
        obstacle=int(arg_o[i]),
        point=point,
        distance=float(clear[i]),
    )


def path_collides(
    arm: Any,
    scene: Any,
    configs: ArrayLike,
    times: ArrayLike | None = None,
    joint_step: float = DEFAULT_JOINT_STEP,
    point_step: float = DEFAULT_POINT_STEP,
) -> bool:
    """True when some densely sampled arm point along the path is inside an (inflated) obstacle."""
    return first_collision(arm, scene, configs, times, joint_step, point_step) is not None


def clearance_dense(
    arm: Any,
    scene: Any,
    q: ArrayLike,
    dt: ArrayLike | None = None,
    point_step: float = DEFAULT_POINT_STEP,
) -> NDArray:
    """``(...)`` sampled clearance of each configuration ``q (..., n)`` (no path interpolation).

    ``dt`` (broadcastable to ``q.shape[:-1]``) moves the obstacles to ``c + v dt``; ``+inf`` for
    an empty scene.
    """
    q_arr = np.asarray(q, dtype=float)
    batch = q_arr.shape[:-1]
    flat = q_arr.reshape(-1, q_arr.shape[-1])
    t = None if dt is None else np.broadcast_to(np.asarray(dt, dtype=float), batch).reshape(-1)
    clear, _, _ = _sample_clearances(arm, _Obstacles(scene), flat, t, point_step, False)
    return clear.reshape(batch)


def min_clearance_dense(
    arm: Any,
    scene: Any,
    configs: ArrayLike,
    times: ArrayLike | None = None,
    joint_step: float = DEFAULT_JOINT_STEP,
    point_step: float = DEFAULT_POINT_STEP,
) -> float:
    """Smallest sampled clearance along the densely interpolated path (+inf for an empty scene)."""
    q, t, _, _ = densify(configs, times, joint_step, _time_step(scene, point_step))
    clear, _, _ = _sample_clearances(arm, _Obstacles(scene), q, t, point_step, False)
    return float(np.min(clear))
