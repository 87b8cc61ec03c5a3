"""The finger-gaiting search's options (:class:`GaitSearchConfig`, SI units), checked where
they enter; the search itself is :class:`~drake_grasp.adaptation.gaiting.GaitSearch`."""

# No `from __future__ import annotations`: yaml_load_typed reads the field types.

import dataclasses
import typing

import numpy as np

from drake_grasp.errors import InvalidInputError

__all__ = ["GAIT_OBJECTIVES", "GaitSearchConfig", "RELOCATABLE", "relocatable_fingers"]

RELOCATABLE = (1, 2)  # index, middle (thumb = 0 stays)
GAIT_OBJECTIVES = ("eq19", "capacity")


def relocatable_fingers(fingers) -> tuple:
    """``fingers`` as a sorted tuple of distinct fingertips the planner may relocate: a non-empty
    collection of the integers 1 (index) and 2 (middle), never the thumb (0). Raises
    InvalidInputError for anything else (a string, a float, a bool, another fingertip)."""
    message = (f"gaiting fingers must be a non-empty list of the fingertips 1 (index) and 2 (middle), never the "
               f"thumb (0); got {fingers!r}")
    if isinstance(fingers, (str, bytes)) or not hasattr(fingers, "__iter__"):
        raise InvalidInputError(message)
    items = list(fingers)
    if not items or any(isinstance(f, (bool, np.bool_)) or not isinstance(f, (int, np.integer)) or int(f) not in
                        RELOCATABLE for f in items):
        raise InvalidInputError(message)
    return tuple(sorted({int(f) for f in items}))


@dataclasses.dataclass
class GaitSearchConfig:
    """Options of Alg. 2 and its load-aware variants (:mod:`~drake_grasp.adaptation.gaiting`).

    Attributes:
        beta: β of Eq. 19 (1: R and L are both metres).
        eps_r: ε_R, m.
        max_nodes: a cap on explored nodes per finger (400: the paper explores 140–280, Fig. 21).
        objective: ``eq19`` (HFTS Eq. 19) or ``capacity`` (the grasp's gravity-load capacity).
        min_margin: m; the pendulum check of the two fingertips left (-inf: off).
        max_move, capacity_mu, capacity_gain, max_evaluations, capacity_edges, capacity_below:
            the capacity objective's limit on the move (m; inf: none), μ, the gain a plan
            must bring (N per N), candidates per finger, cone edges, and the capacity above
            which a grasp is not relocated (N per N; inf: off).
        fingers: the fingertips the planner may relocate, a subset of (1, 2) (default both,
            as the paper).
    """

    beta: float = 1.0
    eps_r: float = 0.01
    max_nodes: int = 400
    objective: str = "eq19"
    min_margin: float = -np.inf
    max_move: float = np.inf
    capacity_mu: float = 1.0
    capacity_gain: float = 0.2
    max_evaluations: int = 120
    capacity_edges: int = 8
    capacity_below: float = np.inf
    fingers: typing.List[int] = dataclasses.field(default_factory=lambda: list(RELOCATABLE))

    def validate(self) -> "GaitSearchConfig":
        """Checks every option (InvalidInputError naming it) and normalises the numbers to
        floats and ``fingers`` to a sorted tuple; returns self."""
        for name in ("beta", "eps_r", "capacity_mu", "capacity_gain", "min_margin", "max_move", "capacity_below"):
            v = getattr(self, name)
            try:
                setattr(self, name, float(v))
            except (TypeError, ValueError):
                raise InvalidInputError(f"gaiting {name} must be a number, got {v!r}") from None
        if not (self.capacity_below > 0):  # inf (off) is valid
            raise InvalidInputError(f"gaiting capacity_below must be > 0 (N per N; inf: off), got {self.capacity_below}")
        if np.isfinite(self.capacity_below) and self.objective != "capacity":
            raise InvalidInputError("gaiting capacity_below acts only with objective='capacity' (Eq. 19 knows no "
                                    f"capacity), got objective {self.objective!r}")
        for name in ("beta", "eps_r", "capacity_mu", "capacity_gain"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise InvalidInputError(f"gaiting {name} must be >= 0, got {v}")
        if self.objective not in GAIT_OBJECTIVES:
            raise InvalidInputError(f"gaiting objective must be one of {GAIT_OBJECTIVES}, got {self.objective!r}")
        if not (self.max_move > 0) or np.isnan(self.min_margin) or self.min_margin == np.inf:
            raise InvalidInputError(f"gaiting max_move must be > 0 (m; inf: no limit) and min_margin a finite number "
                                    f"(m; -inf: off); got {self.max_move}, {self.min_margin}")
        for name, lo in (("max_evaluations", 1), ("capacity_edges", 3)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise InvalidInputError(f"gaiting {name} must be an integer >= {lo}, got {v!r}")
        self.fingers = relocatable_fingers(self.fingers)
        return self

    def changed(self) -> dict:
        """The options that differ from the defaults (``fingers`` as a list), for fingerprints."""
        default = GaitSearchConfig().validate()
        mine = dataclasses.replace(self).validate()
        return {f.name: (list(getattr(mine, f.name)) if f.name == "fingers" else getattr(mine, f.name))
                for f in dataclasses.fields(self) if getattr(mine, f.name) != getattr(default, f.name)}
