"""The elastic strip (Brock & Khatib 2002): a trajectory deformed every tick by internal
contraction and external repulsion (:mod:`.forces`, each law with its formula), kept connected by
bubbles (:mod:`.bubbles`), optionally task-consistent (:mod:`.task_consistent`), reporting a
:class:`StripStatus`. :class:`ElasticStrip` (:mod:`.elastic_strip`, the update) is made of the
nodes' time stamps and clearances (:mod:`.evaluate`), their insertion and removal (:mod:`.nodes`),
the deformation sweep (:mod:`.deform`) and the verdict (:mod:`.judge`).
"""

from elastic.strip.elastic_strip import ElasticStrip
from elastic.strip.status import (
    BLOCKED_AHEAD,
    BROKEN_ATTACH,
    BROKEN_COLLISION,
    BROKEN_CONVERGENCE,
    BROKEN_GAP,
    BROKEN_GOAL,
    StripStatus,
)

__all__ = [
    "BLOCKED_AHEAD",
    "BROKEN_ATTACH",
    "BROKEN_COLLISION",
    "BROKEN_CONVERGENCE",
    "BROKEN_GAP",
    "BROKEN_GOAL",
    "ElasticStrip",
    "StripStatus",
]
