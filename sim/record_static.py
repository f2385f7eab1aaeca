"""What a recording holds once (``static=True``): the box, each obstacle's shape, and the colours
and radii of the per-tick geometry, under the entity paths of :mod:`sim.schema`.

The arm's links are drawn one strip per link at the world's radius of that link
(``World.link_radii``: the pymunk segments' radii), so a thin link looks thin.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr

from sim import schema
from sim.rate_limits import RATE_METRICS

if TYPE_CHECKING:
    from sim.world import World


def log_static(rec: rr.RecordingStream, world: World) -> None:
    """Log the world's static geometry and the styles of the per-tick geometry to ``rec``."""
    log_box(rec, world)
    log_obstacle_shapes(rec, world)
    log_styles(rec, world)


def log_box(rec: rr.RecordingStream, world: World) -> None:
    """The y-flip on the world root, the walls and the pedestal."""
    rec.log(schema.WORLD, rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
    walls = np.asarray(world.walls, dtype=float)
    outline = np.vstack((walls[:, 0], walls[:1, 0]))
    rec.log(schema.WALLS, rr.LineStrips2D([outline], colors=schema.WALL_COLOR), static=True)
    center, radius = world.pedestal
    if radius > 0:
        disc = rr.Points2D([center], radii=[radius], colors=schema.PEDESTAL_COLOR)
        rec.log(schema.PEDESTAL, disc, static=True)


def log_obstacle_shapes(rec: rr.RecordingStream, world: World) -> None:
    """Each obstacle's shape in its own frame, and the style of its velocity arrow."""
    speeds = np.asarray(world.nominal_speeds, dtype=float)
    for s in world.obstacle_states():
        color = schema.MOVING_COLOR if speeds[s.index] > 0 else schema.STATIC_COLOR
        path = schema.obstacle_path(s.index)
        if s.vertices is None:
            shape: Any = rr.Points2D([[0.0, 0.0]], radii=[s.radius], colors=color)
        else:
            local = np.asarray(s.vertices) - np.asarray(s.position)
            shape = rr.LineStrips2D([np.vstack((local, local[:1]))], colors=color, radii=0.08)
        rec.log(f"{path}/shape", shape, static=True)
        arrow = rr.Arrows2D.from_fields(origins=[[0.0, 0.0]], colors=color, radii=0.06)
        rec.log(f"{path}/velocity", arrow, static=True)
        style = rr.LineStrips2D.from_fields(colors=schema.PREDICTION_COLOR, radii=0.05)
        rec.log(schema.prediction_path(s.index), style, static=True)


def log_styles(rec: rr.RecordingStream, world: World) -> None:
    """Colours and radii of the per-tick geometry, and the names of the metrics' series.

    ``world/arm/links`` gets ``(n,)`` radii, one per link strip (``World.link_radii``).
    """
    link_r = np.asarray(world.link_radii, dtype=float)  # (n,): one strip per link
    styles = (
        (schema.ARM_LINKS, rr.LineStrips2D.from_fields(radii=link_r, colors=schema.ARM_COLOR)),
        (schema.ARM_JOINTS, rr.Points2D.from_fields(radii=0.3, colors=schema.JOINT_COLOR)),
        (schema.STRIP_CONFIGS, rr.LineStrips2D.from_fields(radii=0.05, colors=schema.STRIP_COLOR)),
        (schema.STRIP_PATH, rr.LineStrips2D.from_fields(radii=0.08, colors=schema.PATH_COLOR)),
        (schema.FORCES, rr.Arrows2D.from_fields(radii=0.05, colors=schema.FORCE_COLOR)),
        (schema.CONTACTS, rr.Points2D.from_fields(radii=0.25, colors=schema.CONTACT_COLOR)),
    )
    for path, arch in styles:
        rec.log(path, arch, static=True)
    for name in (*schema.STANDARD_METRICS, *RATE_METRICS):
        rec.log(schema.metric_path(name), rr.SeriesLines(names=name), static=True)
