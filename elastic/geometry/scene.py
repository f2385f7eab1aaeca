"""The scene snapshot the planners and the strip perceive: a tuple of obstacles
(:mod:`elastic.geometry.obstacles`), packed once for the clearance kernels.

A :class:`Scene` is immutable plain numpy. Everything is validated on construction, so code
downstream can trust it.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic import jit
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.clearance import ClearanceKernel
from elastic.geometry.obstacles import Circle, Obstacle, Polygon, _seconds
from elastic.geometry.packed import PackedScene, read_only
from elastic.geometry.paths import constant_table, pack_tables
from elastic.geometry.primitives import (
    segment_circle_xy,
    segment_polygon,
)


class LinkDistances(NamedTuple):
    """Signed distances between every link and every obstacle, with witnesses.

    Shapes for configurations ``(..., n)`` and M obstacles: ``(..., n, M)`` and ``(..., n, M, 2)``.
    Distances are between link capsules and obstacles (the link radius is subtracted); the
    witness point on the link is on its centreline.
    """

    distance: NDArray
    s: NDArray
    point_link: NDArray
    point_obstacle: NDArray
    normal: NDArray


def _query(arm: PlanarArm, q: ArrayLike, dt: ArrayLike | None) -> tuple[NDArray, NDArray | None]:
    """A distance query's ``q (..., n)`` and ``dt`` as float arrays, checked.

    Raises:
        InputError: ``arm`` not a PlanarArm; ``q`` not numeric, not finite or not ``(..., n)``;
            ``dt`` not numeric, not finite or not broadcastable to ``q.shape[:-1]``.
    """
    if not isinstance(arm, PlanarArm):
        raise InputError(f"arm must be a PlanarArm, got {type(arm).__name__}")
    try:
        q_arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"q must be numeric configurations (..., {arm.n}), got {q!r}") from exc
    if q_arr.ndim == 0 or q_arr.shape[-1] != arm.n:
        raise InputError(f"q must have shape (..., {arm.n}) for this arm, got {q_arr.shape}")
    if not np.isfinite(q_arr).all():
        raise InputError(f"q must be finite, got {q!r}")
    if dt is None:
        return q_arr, None
    try:
        dt_arr = np.asarray(dt, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"dt must be numeric time offsets (s), got {dt!r}") from exc
    batch = q_arr.shape[:-1]
    if dt_arr.ndim and dt_arr.shape != batch:
        try:
            ok = np.broadcast_shapes(dt_arr.shape, batch) == batch
        except ValueError:
            ok = False
        if not ok:
            raise InputError(f"dt of shape {dt_arr.shape} does not broadcast to {batch}")
    if not np.isfinite(dt_arr).all():
        raise InputError(f"dt must be finite, got {dt!r}")
    return q_arr, dt_arr


def _frozen(arr: NDArray) -> NDArray:
    """``arr`` (a new array) made read-only."""
    arr.setflags(write=False)
    return arr


def _pack(obs: tuple[Obstacle, ...]) -> PackedScene:
    """The obstacles' :class:`~elastic.geometry.packed.PackedScene` (polygons padded with vertex 0).

    One pass over the obstacles and one array per field: a scene is packed every control tick.
    """
    c_idx: list[int] = []
    c_xy: list[NDArray] = []
    c_r: list[float] = []
    c_v: list[NDArray] = []
    p_idx: list[int] = []
    verts: list[NDArray] = []
    p_v: list[NDArray] = []
    paths = False
    for i, o in enumerate(obs):
        paths = paths or o.path is not None
        if isinstance(o, Circle):
            c_idx.append(i)
            c_xy.append(o.center)
            c_r.append(o.radius)
            c_v.append(o.velocity)
        else:
            p_idx.append(i)
            verts.append(o.vertices)
            p_v.append(o.velocity)
    counts = np.array([len(v) for v in verts], dtype=int)
    width = int(counts.max()) if len(verts) else 3
    if len(verts) and (counts == width).all():
        padded = np.array(verts, dtype=float)
    else:
        padded = np.zeros((len(verts), width, 2))
        for j, v in enumerate(verts):
            padded[j, : len(v)] = v
            padded[j, len(v) :] = v[0]  # zero-length edges
    # Centroid of the real vertices: the padding repeats vertex 0 (width - count) times.
    extra = (width - counts)[:, None]
    center = (padded.sum(axis=1) - extra * padded[:, 0]) / np.maximum(counts, 1)[:, None]
    gap = padded - center[:, None, :]
    radius = np.sqrt(np.max(gap[..., 0] ** 2 + gap[..., 1] ** 2, axis=1, initial=0.0))
    c_path = _path_tables([obs[i] for i in c_idx], c_v, paths)
    p_path = _path_tables([obs[i] for i in p_idx], p_v, paths)
    return PackedScene(
        circle_index=_frozen(np.array(c_idx, dtype=int)),
        circle_center=_frozen(np.array(c_xy, dtype=float).reshape(-1, 2)),
        circle_radius=_frozen(np.array(c_r, dtype=float)),
        circle_velocity=_frozen(np.array(c_v, dtype=float).reshape(-1, 2)),
        polygon_index=_frozen(np.array(p_idx, dtype=int)),
        polygon_vertices=_frozen(padded),
        polygon_velocity=_frozen(np.array(p_v, dtype=float).reshape(-1, 2)),
        polygon_center=_frozen(center.reshape(-1, 2)),
        polygon_radius=_frozen(radius),
        circle_path_time=c_path[0],
        circle_path_offset=c_path[1],
        circle_path_rate=c_path[2],
        polygon_path_time=p_path[0],
        polygon_path_offset=p_path[1],
        polygon_path_rate=p_path[2],
        size=len(obs),
    )


def _path_tables(
    family: list[Obstacle], velocities: list[NDArray], paths: bool
) -> tuple[NDArray, NDArray, NDArray]:
    """One family's packed path tables (:func:`elastic.geometry.paths.pack_tables`), read-only;
    without
    any path in the scene, the one-knot tables of the constant velocities."""
    if not paths:
        rates = np.array(velocities, dtype=float).reshape(-1, 1, 2)
        tables = (np.zeros((len(family), 1)), np.zeros((len(family), 1, 2)), rates)
    else:
        tables = pack_tables(
            [o.path.table() if o.path is not None else constant_table(o.velocity) for o in family]
        )
    return _frozen(tables[0]), _frozen(tables[1]), _frozen(tables[2])


class Scene:
    """An immutable snapshot of the obstacles.

    Args:
        obstacles: circles and convex polygons, in the order their distances are reported.
    """

    def __init__(self, obstacles: Iterable[Obstacle] = ()) -> None:
        obs = tuple(obstacles)
        for i, o in enumerate(obs):
            if not isinstance(o, (Circle, Polygon)):
                raise InputError(
                    f"obstacle {i} must be a Circle or Polygon, got {type(o).__name__}"
                )
        self._obstacles = obs
        self._packed = _pack(obs)
        if self._packed.has_paths:
            self._speeds = read_only([o.speed for o in obs])
        else:
            vel = np.array([o.velocity for o in obs]).reshape(-1, 2)
            self._speeds = read_only(np.hypot(vel[:, 0], vel[:, 1]))
        self._kernels: dict[tuple, ClearanceKernel] = {}

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """The obstacles, in order."""
        return self._obstacles

    def __len__(self) -> int:
        return len(self._obstacles)

    def __repr__(self) -> str:
        return f"Scene({list(self._obstacles)!r})"

    @property
    def packed(self) -> PackedScene:
        """The obstacles as per-family arrays (:class:`~elastic.geometry.packed.PackedScene`),
        built once."""
        return self._packed

    @property
    def has_polygons(self) -> bool:
        """True when some obstacle is a :class:`Polygon`."""
        return bool(self._packed.polygon_index.size)

    @property
    def speeds(self) -> NDArray:
        """``(M,)`` obstacle speed bounds (length units / s): ``|velocity|``, or for an obstacle
        with a path its fastest segment (the bound every certificate assumes)."""
        return self._speeds

    @property
    def max_speed(self) -> float:
        """The fastest obstacle's speed (0 for an empty or static scene)."""
        return float(self._speeds.max()) if len(self._speeds) else 0.0

    def predict(self, dt: float) -> Scene:
        """The scene ``dt`` seconds later, every obstacle moved at its constant velocity or along
        its path (past the path's end, at its last velocity); the rest of each path is kept.

        Raises:
            InputError: ``dt`` (s) or a moved obstacle is not finite.
        """
        t = _seconds(dt)
        return Scene(o.moved(t) for o in self._obstacles)

    def distances(self, arm: PlanarArm, q: ArrayLike, dt: ArrayLike | None = None) -> LinkDistances:
        """Signed distances from each link capsule of ``arm`` at ``q (..., n)`` to each obstacle.

        Args:
            arm: the arm.
            q: configurations ``(..., n)``.
            dt: optional time offsets (s) broadcastable to ``q.shape[:-1]``: each configuration is
                checked against the obstacles predicted ``dt`` later (:meth:`predict`).

        Returns:
            :class:`LinkDistances` with shapes ``(..., n, M)`` (and ``(..., n, M, 2)``).

        Raises:
            InputError: ``q`` not finite ``(..., n)``, ``dt`` not finite or not broadcastable.
        """
        q_arr, dt_arr = _query(arm, q, dt)
        ax, ay, bx, by = arm.segment_xy(q_arr)  # (..., n)
        batch = ax.shape  # (..., n)
        pk = self._packed
        dist = np.empty((*batch, pk.size))
        s = np.empty((*batch, pk.size))
        p_link = np.empty((*batch, pk.size, 2))
        p_obs = np.empty((*batch, pk.size, 2))
        normal = np.empty((*batch, pk.size, 2))
        if dt_arr is not None:
            dt_arr = dt_arr[..., None, None]
        if pk.circle_index.size:
            idx, radius = pk.circle_index, pk.circle_radius
            cx, cy = pk.circle_center[:, 0], pk.circle_center[:, 1]
            if dt_arr is not None:  # (..., 1, Mc)
                shift = pk.circle_shift(dt_arr)
                cx, cy = cx + shift[..., 0], cy + shift[..., 1]
            r = segment_circle_xy(ax, ay, bx, by, cx, cy, witnesses=True)
            dist[..., idx] = r[0] - radius
            s[..., idx] = r[1]
            p_link[..., idx, 0], p_link[..., idx, 1] = r[2], r[3]
            nx, ny = r[4], r[5]
            normal[..., idx, 0], normal[..., idx, 1] = nx, ny
            p_obs[..., idx, 0] = cx + radius * nx
            p_obs[..., idx, 1] = cy + radius * ny
        if pk.polygon_index.size:
            a = np.stack((ax, ay), axis=-1)[..., None, :]  # (..., n, 1, 2)
            b = np.stack((bx, by), axis=-1)[..., None, :]
            v = pk.polygon_vertices  # (Mp, V, 2)
            if dt_arr is not None:  # (..., 1, Mp, V, 2)
                v = v + pk.polygon_shift(dt_arr)[..., None, :]
            res = segment_polygon(a, b, v)
            self._scatter((dist, s, p_link, p_obs, normal), res, pk.polygon_index)
        dist -= arm.link_radii[:, None]
        return LinkDistances(dist, s, p_link, p_obs, normal)

    @staticmethod
    def _scatter(out: tuple[NDArray, ...], result: Any, idx: NDArray) -> None:
        """Write one obstacle family's results into the columns ``idx`` of ``out``."""
        scalar_ndim = out[0].ndim
        for dst, src in zip(out, result, strict=True):
            if dst.ndim == scalar_ndim:
                dst[..., idx] = np.broadcast_to(src, (*dst.shape[:-1], len(idx)))
            else:
                dst[..., idx, :] = np.broadcast_to(src, (*dst.shape[:-2], len(idx), 2))

    def kernel(self, arm: PlanarArm) -> ClearanceKernel:
        """The distance-only :class:`~elastic.geometry.clearance.ClearanceKernel` for ``arm``
        (cached).

        Its methods take validated arrays: the fast path for callers that hold them.
        """
        if not isinstance(arm, PlanarArm):
            raise InputError(f"arm must be a PlanarArm, got {type(arm).__name__}")
        key = arm.cache_key
        kernel = self._kernels.get(key)
        if kernel is None:
            kernel = self._kernels[key] = ClearanceKernel(arm, self._packed)
        return kernel

    def clearance(self, arm: PlanarArm, q: ArrayLike, dt: ArrayLike | None = None) -> NDArray:
        """Signed minimum distance ``(...)`` between the arm's link capsules and the obstacles.

        Negative means overlap; ``+inf`` for an empty scene. ``dt`` as in :meth:`distances`.
        Validates ``q`` and ``dt`` (:class:`~elastic.errors.InputError`); callers holding
        validated arrays in a hot loop use :meth:`kernel` directly.
        """
        q_arr, dt_arr = _query(arm, q, dt)
        return self.kernel(arm).clearance(q_arr, dt_arr)

    def clearance_per_obstacle(
        self, arm: PlanarArm, q: ArrayLike, dt: ArrayLike | None = None
    ) -> NDArray:
        """Signed distance ``(..., M)`` from the arm (nearest link) to each obstacle (validated)."""
        q_arr, dt_arr = _query(arm, q, dt)
        return self.kernel(arm).per_obstacle(q_arr, dt_arr)


_WARM = threading.Event()


def warm_up() -> None:
    """Compile (or load from numba's disk cache) the clearance kernels now, once per process, at
    the one specialisation a control loop calls, so that its first tick does not wait for them."""
    if _WARM.is_set() or not jit.compiled():
        return
    _WARM.set()
    arm = PlanarArm((10.0, 7.0))
    scene = Scene([Circle((-8.0, 8.0), 1.0), Polygon([(5, 5), (7, 5), (7, 7)], (0.5, 0.0))])
    kern = scene.kernel(arm)
    q = np.array([[1.5, 0.7], [2.0, 1.0]])
    kern.per_obstacle(q, np.zeros(2), 1.0)
    kern.witnesses(q, None, 2.0)
    kern.repulsion(q, np.zeros(2), 2.0, 1.0)
    own = PlanarArm((6.0, 5.0, 4.0), link_radius=0.1, self_collision=True)
    scene.kernel(own).repulsion(np.array([[0.3, 2.0, 2.0]]), None, 2.0, 1.0)


jit.register_warm_up(warm_up)
