"""sim: the pymunk world, the Rerun recorder and the programs a user runs.

``from sim.world import World`` is the fixed public name; the recorder lives in ``sim.record``
(kept out of this ``__init__`` so that using the world does not import Rerun).
"""

from sim.episode import EpisodeConfig, run_episode
from sim.results import EpisodeResult, Progress
from sim.scenarios import MODES
from sim.world import Contact, ObstacleState, World

__all__ = [
    "MODES",
    "Contact",
    "EpisodeConfig",
    "EpisodeResult",
    "ObstacleState",
    "Progress",
    "World",
    "run_episode",
]
