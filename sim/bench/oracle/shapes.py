"""Obstacles grown or shrunk by a signed margin, as convex sets ``conv(W) + disc(rho)``.

The oracle asks one question of a link at a grid point: does its centreline meet the set
``K_R = {x : sd(x, O) < R}`` of an obstacle ``O`` (``sd`` the signed distance, negative inside)?
``R`` is the link's radius plus a margin that may be negative (the optimistic bound subtracts a
cell's bubble, the witness adds its padding). ``K_R`` is convex, and this module writes it as a
*rounded polygon* :class:`Shape`: local vertices ``W`` and a rounding ``rho >= 0``,
``K_R = conv(W) + disc(rho)`` (the interior: a point on its boundary does not meet it):

- a disc of radius ``r``: ``W`` its centre, ``rho = r + R`` (no set when ``rho <= 0``);
- a polygon, ``R > 0``: ``W`` its vertices, ``rho = R``;
- a polygon, ``R <= 0``: ``W`` the polygon eroded by ``-R`` (every edge moved inward, the
  half-planes intersected), ``rho = 0`` (no set when the erosion is empty).

Obstacles only translate, so a shape is built once per obstacle and margin, in the obstacle's
local frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

_TINY = 1e-12  # edges shorter than this (length units) are padding or clipping debris


class Shape(NamedTuple):
    """A rounded convex polygon ``conv(vertices) + disc(rounding)`` in an obstacle's frame.

    Attributes:
        vertices: ``(V, 2)`` CCW vertices (``V = 1`` for a disc).
        rounding: ``rho >= 0`` (length units).
    """

    vertices: NDArray
    rounding: float


class ShapeBatch(NamedTuple):
    """The shapes of one margin, padded to a common vertex count for vectorised tests.

    ``S`` shapes with at most ``V`` vertices; a shape with fewer repeats its vertex 0.

    Attributes:
        obstacle: ``(S,)`` the obstacle each shape belongs to.
        vertices: ``(S, V, 2)`` local vertices.
        rounding: ``(S,)``.
        normals: ``(S, V, 2)`` outward unit normal of edge ``v_i -> v_{i+1}`` (zero for padding).
        edge_ok: ``(S, V)`` the edge is real (longer than a tiny length).
        polygon: ``(S,)`` the shape has at least three real edges (else it is a disc).
    """

    obstacle: NDArray
    vertices: NDArray
    rounding: NDArray
    normals: NDArray
    edge_ok: NDArray
    polygon: NDArray

    def __len__(self) -> int:
        return len(self.obstacle)


def erode(vertices: NDArray, depth: float) -> NDArray:
    """``(V', 2)`` the convex CCW polygon ``vertices`` with every edge moved inward by ``depth``
    (>= 0): the intersection of its shifted half-planes; ``(0, 2)`` when that is empty."""
    poly = np.asarray(vertices, dtype=float)
    if depth <= 0.0:
        return poly.copy()
    edges = np.roll(poly, -1, axis=0) - poly
    for p0, e in zip(poly, edges, strict=True):
        length = float(np.hypot(*e))
        if length <= _TINY:
            continue
        n = np.array([e[1], -e[0]]) / length  # outward for a CCW polygon
        poly = _clip(poly, n, float(n @ p0) - depth)
        if len(poly) == 0:
            break
    return poly


def _clip(poly: NDArray, n: NDArray, c: float) -> NDArray:
    """The convex polygon ``poly`` cut to the half-plane ``n . x <= c`` (Sutherland-Hodgman)."""
    out: list[NDArray] = []
    s = poly @ n - c
    for i in range(len(poly)):
        j = (i + 1) % len(poly)
        if s[i] <= 0.0:
            out.append(poly[i])
        if (s[i] < 0.0 < s[j]) or (s[j] < 0.0 < s[i]):
            t = s[i] / (s[i] - s[j])
            out.append(poly[i] + t * (poly[j] - poly[i]))
    return np.array(out, dtype=float).reshape(-1, 2)


def grow(radius: float, local_vertices: NDArray | None, margin: float) -> Shape | None:
    """``K_R`` of one obstacle for ``R = margin`` (module docstring); None when it is empty.

    Args:
        radius: the disc's radius (ignored for a polygon).
        local_vertices: ``(V, 2)`` CCW polygon vertices in the obstacle's frame, None for a disc.
        margin: ``R`` (length units, any sign).
    """
    if local_vertices is None:
        rho = float(radius) + margin
        return Shape(np.zeros((1, 2)), rho) if rho > 0.0 else None
    if margin > 0.0:
        return Shape(np.asarray(local_vertices, dtype=float), margin)
    eroded = erode(local_vertices, -margin)
    return Shape(eroded, 0.0) if len(eroded) >= 3 else None


def batch(radii: NDArray, local_vertices: Sequence[NDArray | None], margin: float) -> ShapeBatch:
    """The non-empty :func:`grow` shapes of every obstacle for one margin, padded."""
    shapes = [(i, s) for i in range(len(radii)) if (s := grow(radii[i], local_vertices[i], margin))]
    v_max = max((len(s.vertices) for _, s in shapes), default=1)
    verts = np.zeros((len(shapes), v_max, 2))
    for k, (_, s) in enumerate(shapes):
        verts[k, : len(s.vertices)] = s.vertices
        verts[k, len(s.vertices) :] = s.vertices[0]
    edges = np.roll(verts, -1, axis=1) - verts
    length = np.hypot(edges[..., 0], edges[..., 1])
    edge_ok = length > _TINY
    normals = (
        np.stack((edges[..., 1], -edges[..., 0]), axis=-1) / np.maximum(length, _TINY)[..., None]
    )
    normals[~edge_ok] = 0.0
    return ShapeBatch(
        obstacle=np.array([i for i, _ in shapes], dtype=np.intp),
        vertices=verts,
        rounding=np.array([s.rounding for _, s in shapes], dtype=float),
        normals=normals,
        edge_ok=edge_ok,
        polygon=edge_ok.sum(axis=1) >= 3,
    )
