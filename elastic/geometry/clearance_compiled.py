"""The compiled paths of :class:`elastic.geometry.clearance.ClearanceKernel` (numba,
:mod:`elastic.jit`).

:func:`per_obstacle` and :func:`witnesses` take a kernel and return what its methods of the same
names return, computed by :mod:`elastic.geometry.clearance_kernels` and
:mod:`elastic.geometry.clearance_witness_kernels` in one call per batch instead of some twenty
numpy calls; the kernel calls them when the compiled kernels are on and its scene
is finite. They agree with the numpy reference to rounding (about 1e-14; the tests compare
them); the rare pairs the compiled witnesses leave, a circle centre or a polygon touching a
link's centreline, are computed by the reference.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.geometry import clearance_reference
from elastic.geometry.witnesses import LinkWitnesses, external_torques_witnesses
from elastic.jit import kernel_array

# A ClearanceKernel (elastic.geometry.clearance, which imports this module: its type is not named).
ClearanceKernel = Any

_MODULES: list[Any] = []


def _kernels() -> Any:
    """:mod:`elastic.geometry.clearance_kernels`, imported on first use (it imports numba)."""
    if not _MODULES:
        from elastic.geometry import clearance_kernels as _kernels_clearance
        from elastic.geometry import clearance_witness_kernels as _kernels_witness
        from elastic.geometry import distance_kernels as _kernels_distance

        _MODULES.extend((_kernels_clearance, _kernels_witness, _kernels_distance))
    return _MODULES[0]


def _witness_kernels() -> Any:
    """:mod:`elastic.geometry.clearance_witness_kernels`, imported on first use."""
    _kernels()
    return _MODULES[1]


def _distance_kernels() -> Any:
    """:mod:`elastic.geometry.distance_kernels`, imported on first use."""
    _kernels()
    return _MODULES[2]


def per_obstacle(
    kern: ClearanceKernel, q: NDArray, dt: ArrayLike | None, exact_below: float
) -> NDArray:
    """``kern.per_obstacle`` by the compiled kernel."""
    k = _kernels()
    lengths, base, radii, circles, polygons, sat, _ = _args(kern)
    batch = q.shape[:-1]
    flat, times = _flat(q, dt)
    out = np.empty((len(flat), kern.m))
    kernel: Any = k.per_obstacle  # a numba dispatcher
    kernel(flat, times, lengths, base, radii, float(exact_below), circles, polygons, sat, out)
    return out.reshape(*batch, kern.m)


def _flat(q: NDArray, dt: ArrayLike | None) -> tuple[NDArray, NDArray]:
    """``(q (K, n), dt (K,))``: the batch flattened for the compiled kernels (dt 0 if None)."""
    flat = kernel_array(q.reshape(-1, q.shape[-1]))
    if dt is None:
        return flat, np.zeros(len(flat))
    times = np.asarray(dt, dtype=float)
    if times.shape != q.shape[:-1]:
        times = np.broadcast_to(times, q.shape[:-1])
    return flat, kernel_array(times.reshape(-1))


def _args(kern: ClearanceKernel) -> tuple:
    """The compiled kernels' scene arguments, built once per ``kern``."""
    if kern.compiled_args is None:
        pk = kern.packed
        if kern.polygon_index.size:
            verts = kernel_array(pk.polygon_vertices)
            sat = _distance_kernels().prepare_sat(verts)
        else:
            sat = (np.zeros((0, 0)),) * 9
        index = kernel_array(pk.circle_index, np.int64)
        kern.compiled_args = (
            kernel_array(kern.lengths),
            kernel_array(kern.arm.base),
            kernel_array(kern.arm.link_radii),
            (index, *map(kernel_array, (pk.circle_center, pk.circle_velocity, pk.circle_radius,
                                     pk.circle_path_time, pk.circle_path_offset,
                                     pk.circle_path_rate))),
            (kernel_array(pk.polygon_index, np.int64),
             *map(kernel_array, (pk.polygon_center, pk.polygon_velocity, pk.polygon_radius,
                              pk.polygon_path_time, pk.polygon_path_offset,
                              pk.polygon_path_rate))),
            tuple(sat),
            kernel_array(kern.rr),
        )  # fmt: skip
    return kern.compiled_args


def witnesses(
    kern: ClearanceKernel, q: NDArray, dt: NDArray | None, within: float
) -> LinkWitnesses:
    """``kern.witnesses`` by the compiled kernel; the rare pairs it leaves (a circle centre or
    a polygon on a centreline) as the reference."""
    k = _witness_kernels()
    lengths, base, radii, circles, polygons, sat, rr = _args(kern)
    batch, n = q.shape[:-1], q.shape[-1]
    flat, times = _flat(q, dt)
    rows = len(flat)
    out = (
        np.empty((rows, n, kern.m)),
        np.empty((rows, n, kern.m), dtype=complex),
        np.empty((rows, n, kern.m), dtype=complex),
        np.empty((rows, n), dtype=complex),
        np.empty((rows, n, len(kern.polygon_index)), dtype=bool),
    )
    kernel: Any = k.witnesses  # a numba dispatcher
    on_line = kernel(flat, times, lengths, base, radii, float(within), circles, polygons,
                     sat, rr, out)  # fmt: skip
    distance, point, normal, origin, inside = out
    if on_line or inside.any():
        _rare_witnesses(kern, flat, times, dt is not None, out, on_line)
    shape = (*batch, n, kern.m)
    return LinkWitnesses(
        distance.reshape(shape), point.reshape(shape), normal.reshape(shape),
        origin.reshape(*batch, n),
    )  # fmt: skip


def _rare_witnesses(
    kern: ClearanceKernel, q: NDArray, dt: NDArray, timed: bool, out: tuple, on_line: bool
) -> None:
    """The reference's witnesses where the compiled kernel leaves them: the circles' when a
    centre lies on a centreline, the polygons' where a centreline touches one."""
    point, normal, inside = out[1], out[2], out[4]
    links = clearance_reference.link_vectors(kern, q)
    if on_line and kern.circle_index.size:
        wc = clearance_reference.circle_witnesses(kern, links, dt if timed else None)
        cols = kern.circle_index
        point[..., cols], normal[..., cols] = wc.point, wc.normal
    if inside.any():
        row, link, poly = np.nonzero(inside)
        pairs = (*clearance_reference.select(links, (row, link)), kern.inv_len2[link, 0])
        everywhere = np.ones(len(poly), dtype=bool)
        pt, nm = clearance_reference.polygon_witnesses(kern, pairs, poly, dt[row], everywhere)
        cols = kern.polygon_index[poly]
        point[row, link, cols], normal[row, link, cols] = pt, nm


def repulsion(
    kern: ClearanceKernel, q: NDArray, dt: NDArray | None, d0: float, k_r: float
) -> tuple[NDArray, NDArray | None]:
    """``(clearance (K,), external torques (K, n) or None)`` of configurations ``q (K, n)``:
    the least distance of ``kern.witnesses(q, dt, d0)`` and
    ``elastic.strip.forces.external_torques_witnesses`` of them (None when no pair is within d0),
    in one compiled pass that keeps no witnesses; rows with a rare pair by the reference."""
    k = _witness_kernels()
    lengths, base, radii, circles, polygons, sat, rr = _args(kern)
    flat, times = _flat(q, dt)
    rows, n = flat.shape
    clear, ext, rare = np.empty(rows), np.empty((rows, n)), np.empty(rows, dtype=bool)
    kernel: Any = k.repulsion  # a numba dispatcher
    close = kernel(flat, times, lengths, base, radii, float(d0), float(k_r), circles, polygons,
                   sat, rr, clear, ext, rare)  # fmt: skip
    if rare.any():
        sub = np.flatnonzero(rare)
        w = witnesses(kern, flat[sub], None if dt is None else times[sub], d0)
        gamma = external_torques_witnesses(w, d0, k_r)
        ext[sub] = 0.0 if gamma is None else gamma
    return clear, ext if close else None
