"""The exception family of the framework.

Every error raised for bad input or a failed plan derives from :class:`ElasticError`, so callers
can catch the whole family at once. Input errors also derive from :class:`ValueError`.
"""

from __future__ import annotations


class ElasticError(Exception):
    """Root of all errors raised by ``elastic``, ``bezier`` and ``sim``."""


class InputError(ElasticError, ValueError):
    """Bad input at a public boundary: NaN, wrong shape, negative radius, unknown option..."""


class UnknownOptionError(InputError):
    """An option (keyword or value) that is not one of the valid ones; the message lists them."""

    def __init__(self, name: str, value: object, valid: tuple[str, ...] | list[str]) -> None:
        super().__init__(f"unknown {name} {value!r}; valid: {', '.join(map(str, valid))}")
        self.name = name
        self.value = value
        self.valid = tuple(valid)


class UnreachableError(InputError):
    """An end-effector point outside the annulus |l1 - l2| <= r <= l1 + l2 of a 2-link arm."""


class PlanningError(ElasticError):
    """A planner could not produce a collision-free trajectory; ``reason`` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class InCollisionError(InputError, PlanningError):
    """The start or goal configuration is itself in collision (both bad input and a failed plan)."""
