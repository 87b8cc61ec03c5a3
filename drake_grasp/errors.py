"""Typed errors. Each says what was wrong and what is valid.

The CLI maps :class:`InvalidInputError` (and its subclasses) to exit code 2 and
:class:`TaskFailedError` to exit code 1.
"""

from __future__ import annotations

from collections.abc import Iterable


class DrakeGraspError(Exception):
    """Base class of every error raised on purpose by drake_grasp."""


class InvalidInputError(DrakeGraspError, ValueError):
    """An input (argument, file, port value, scenario field) is not usable."""


class UnknownNameError(InvalidInputError, KeyError):
    """A name (object, preshape, model set, ...) is not one of the valid ones."""

    def __init__(self, kind: str, name: str, valid: Iterable[str]):
        self.kind = kind
        self.name = name
        self.valid = sorted(valid)
        super().__init__(f"unknown {kind} {name!r}; valid: {', '.join(self.valid)}")

    def __str__(self) -> str:  # KeyError would quote the message otherwise
        return self.args[0]

    def __reduce__(self):  # picklable (worker processes raise it): rebuilt from its three parts
        return type(self), (self.kind, self.name, self.valid)


class MeshError(InvalidInputError):
    """A mesh that cannot be made usable (unreadable, degenerate, zero volume, absurd scale)."""


class ModelUnavailableError(DrakeGraspError):
    """A robot model set was requested that this machine cannot load (e.g. offline)."""


class PlanningError(DrakeGraspError):
    """A planner could not produce a result (singular Jacobian, unreachable target, ...)."""


class SingularJacobianError(PlanningError):
    """A Jacobian needed by a Newton-type iteration is singular or ill-conditioned."""


class UnreachableTargetError(PlanningError):
    """A target is outside what the robot (or the field) can reach."""


class TaskFailedError(DrakeGraspError):
    """The simulated task ran but failed (e.g. the object was dropped)."""
