"""What an episode drives: the controller protocol and the records it hands back.

:func:`sim.episode.run_episode` builds one controller per leg with a factory
``(arm, goal (n,), config) -> Controller`` and calls :meth:`Controller.step` once per control
tick. :class:`elastic.control.replanner.Replanner` is one (its
:class:`~elastic.control.replanner.Command` is a
:class:`ControlCommand`, its :class:`~elastic.control.events.Event` an :class:`EventRecord`, its
:class:`~elastic.strip.ElasticStrip` a :class:`StripView`); the benchmark's baselines are
others. The protocols are structural: a controller does not inherit from them.

Two methods are optional, looked up by name: ``close()`` (called when the controller's leg ends,
and on an exception or Ctrl-C: it may own a planner process) and ``catch_up()`` (called between
steps under measured latency by a controller that plans beside the loop, to wait on the wall
clock for its background plan; :meth:`elastic.control.replanner.Replanner.catch_up`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from numpy.typing import NDArray

from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene

if TYPE_CHECKING:
    from sim.episode_config import EpisodeConfig


class EventRecord(Protocol):
    """One thing a controller (or the episode) reports; recorded in the ``events`` log."""

    @property
    def kind(self) -> str:
        """A short identifier, e.g. ``strip_broken`` (:data:`sim.schema.EVENT_LEVELS`)."""
        ...

    @property
    def message(self) -> str:
        """One human-readable line."""
        ...

    @property
    def reason(self) -> str | None:
        """Why, if known (appended to the message when it does not already say it)."""
        ...

    @property
    def seconds(self) -> float | None:
        """Wall-clock seconds a planner took, if one ran."""
        ...


@dataclass(frozen=True)
class EpisodeEvent:
    """An event of the episode itself (not of a controller), e.g. ``leg`` or ``interrupted``."""

    kind: str
    message: str
    reason: str | None = None
    seconds: float | None = None


class StripView(Protocol):
    """What the recorder draws of a controller's elastic strip."""

    @property
    def configs(self) -> NDArray:
        """``(N, n)`` the strip's nodes (rad)."""
        ...

    def workspace_forces(self) -> tuple[NDArray, NDArray]:
        """``(points (K, 2), vectors (K, 2))``: the repulsive forces on the nodes' links."""
        ...


class ControlCommand(Protocol):
    """What a controller asks for in one tick."""

    @property
    def q(self) -> NDArray:
        """``(n,)`` the configuration to be at after ``dt`` (rad)."""
        ...

    @property
    def qdot(self) -> NDArray:
        """``(n,)`` the commanded joint velocity (rad/s)."""
        ...

    @property
    def events(self) -> Sequence[EventRecord]:
        """This tick's events, in order."""
        ...

    @property
    def clearance(self) -> float:
        """Clearance at ``q_now`` (length units), or nan when the controller did not measure it
        (the episode then measures it against the same scene)."""
        ...


class Controller(Protocol):
    """Drives the arm toward one goal, one tick at a time.

    Attributes:
        breaks: strips broken so far (0 for a controller without a strip).
        fallbacks: fallback plans made.
        fallback_failures: fallback plans that failed.
        evasions: times it started evading.
        holds: times it started holding still.
    """

    @property
    def breaks(self) -> int: ...

    @property
    def fallbacks(self) -> int: ...

    @property
    def fallback_failures(self) -> int: ...

    @property
    def evasions(self) -> int: ...

    @property
    def holds(self) -> int: ...

    def step(self, q_now: NDArray, scene: Scene, dt: float) -> ControlCommand:
        """The command for the tick of ``dt`` s that starts at ``q_now`` (rad) among ``scene``."""
        ...

    @property
    def done(self) -> bool:
        """True while the arm rests at the goal."""
        ...

    @property
    def strip(self) -> StripView | None:
        """The strip being followed, for the recorder (None without one)."""
        ...


ControllerFactory = Callable[[PlanarArm, NDArray, "EpisodeConfig"], Controller]
"""``(arm, goal (n,), config) -> controller``: builds the controller of one leg
(``config``: a :class:`sim.episode_config.EpisodeConfig`)."""
