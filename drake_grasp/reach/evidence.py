"""Belief functions (Dempster–Shafer evidence) and minimum-entropy disambiguation.

A :class:`BeliefFunction` lives on a frame of discernment ``Θ`` (a tuple of class
names) and assigns a basic probability mass ``b(q)`` to focal elements ``q ⊆ Θ``
(frozensets of class names). Masses are non-negative and sum to 1.

Remaining mass. The reach paper's example (§2.1.2) lists masses that sum to 0.84.
:meth:`BeliefFunction.with_ignorance` gives the remainder to the whole frame ``Θ``
(total ignorance). Mass on ``Θ`` is *not* counted in the class entropy: every class is
in ``Θ``, so it does not tell the classes apart, and counting it would only add the same
term ``-b(Θ) log10 b(Θ)`` to every class.

Class entropy (reach paper §2.1.1; the printed formula is damaged, this is the form
checked against the printed numbers in ``papers/README.md``)::

    h(w) = - sum_{q ∋ w, q ≠ Θ} b(q) log10 b(q)
           - sum_{q ∋ w, |q| > 1, q ≠ Θ} s(w, q) log10 s(w, q)

where ``s(w, q)`` is class ``w``'s share inside the composite element ``q`` (shares of one
``q`` sum to 1). The paper gives the shares explicitly (PYRD .4 / LSHP .6) and does not
say where they come from. Default here: shares proportional to each class's own
singleton mass ``b({w})``; equal shares when all those masses are zero.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from drake_grasp.errors import InvalidInputError, UnknownNameError

#: Tolerance on the sum of the masses.
MASS_SUM_TOL = 1e-6
#: Conflict above ``1 - TOTAL_CONFLICT_TOL`` counts as total conflict.
TOTAL_CONFLICT_TOL = 1e-12


class TotalConflictError(InvalidInputError):
    """Two belief functions share no focal element intersection (Dempster's K = 1)."""


FocalElement = frozenset


def _as_element(q: Iterable[str] | str, frame: tuple[str, ...]) -> frozenset:
    element = frozenset([q]) if isinstance(q, str) else frozenset(q)
    if not element:
        raise InvalidInputError("a focal element must not be the empty set")
    unknown = element.difference(frame)
    if unknown:
        raise UnknownNameError("class", sorted(unknown)[0], frame)
    return element


class BeliefFunction:
    """A basic probability assignment over a frame of discernment.

    Args:
        frame: class names (the frame of discernment ``Θ``), unique, non-empty.
        masses: focal element (a class name, or an iterable of class names) → mass.
            Elements listed twice (e.g. ``("A", "B")`` and ``("B", "A")``) are summed.
            Zero masses are dropped.

    Raises:
        InvalidInputError: empty frame or belief, duplicate class names, a negative or
            non-finite mass, an empty focal element, masses not summing to 1 within 1e-6.
        UnknownNameError: a focal element names a class not in ``frame``.
    """

    __slots__ = ("frame", "masses")

    def __init__(self, frame: Iterable[str], masses: Mapping):
        frame = tuple(frame)
        if not frame:
            raise InvalidInputError("the frame of discernment is empty; give at least one class")
        if len(set(frame)) != len(frame):
            raise InvalidInputError(f"duplicate class names in frame {frame}")
        clean: dict[frozenset, float] = {}
        for q, m in masses.items():
            element = _as_element(q, frame)
            m = float(m)
            if not math.isfinite(m) or m < 0.0:
                raise InvalidInputError(
                    f"mass of {sorted(element)} is {m}; masses must be finite and >= 0"
                )
            if m > 0.0:
                clean[element] = clean.get(element, 0.0) + m
        if not clean:
            raise InvalidInputError("the belief function is empty: no focal element with mass > 0")
        total = math.fsum(clean.values())
        if abs(total - 1.0) > MASS_SUM_TOL:
            raise InvalidInputError(
                f"masses sum to {total:.9g}; they must sum to 1 within {MASS_SUM_TOL:g} "
                "(use BeliefFunction.with_ignorance to give the remainder to the frame)"
            )
        self.frame: tuple[str, ...] = frame
        self.masses: dict[frozenset, float] = {q: m / total for q, m in clean.items()}

    # -- construction -------------------------------------------------------------
    @classmethod
    def with_ignorance(cls, frame: Iterable[str], masses: Mapping) -> BeliefFunction:
        """Like the constructor, but gives ``1 - sum(masses)`` to the whole frame ``Θ``.

        Raises:
            InvalidInputError: the masses sum to more than 1 (+1e-6), or as the constructor.
        """
        frame = tuple(frame)
        total = math.fsum(float(m) for m in masses.values())
        if total > 1.0 + MASS_SUM_TOL:
            raise InvalidInputError(f"masses sum to {total:.9g} > 1; nothing is left for ignorance")
        full = dict(masses)
        rest = 1.0 - total
        if rest > 0.0:
            full[frozenset(frame)] = full.get(frozenset(frame), 0.0) + rest
        return cls(frame, full)

    @classmethod
    def vacuous(cls, frame: Iterable[str]) -> BeliefFunction:
        """Total ignorance: all mass on ``Θ`` (the neutral element of Dempster's rule)."""
        frame = tuple(frame)
        return cls(frame, {frozenset(frame): 1.0})

    # -- queries ------------------------------------------------------------------
    @property
    def theta(self) -> frozenset:
        """The whole frame as a focal element."""
        return frozenset(self.frame)

    def mass(self, q: Iterable[str] | str) -> float:
        """``b(q)``; 0 for a subset that is not a focal element."""
        return self.masses.get(_as_element(q, self.frame), 0.0)

    def belief(self, a: Iterable[str] | str) -> float:
        """``Bel(A) = sum_{q ⊆ A} b(q)``."""
        a = _as_element(a, self.frame)
        return math.fsum(m for q, m in self.masses.items() if q <= a)

    def plausibility(self, a: Iterable[str] | str) -> float:
        """``Pl(A) = sum_{q ∩ A ≠ ∅} b(q)``."""
        a = _as_element(a, self.frame)
        return math.fsum(m for q, m in self.masses.items() if q & a)

    def pignistic(self) -> dict[str, float]:
        """Smets' pignistic probability: each mass split equally among its classes."""
        p = dict.fromkeys(self.frame, 0.0)
        for q, m in self.masses.items():
            for w in q:
                p[w] += m / len(q)
        return p

    def composite_elements(self) -> list[frozenset]:
        """Focal elements with more than one class, other than ``Θ``."""
        return [q for q in self.masses if len(q) > 1 and q != self.theta]

    def __repr__(self) -> str:
        items = sorted(self.masses.items(), key=lambda kv: (len(kv[0]), sorted(kv[0])))
        body = ", ".join(
            ("Θ" if q == self.theta else "{" + ",".join(w for w in self.frame if w in q) + "}")
            + f": {m:.4g}"
            for q, m in items
        )
        return f"BeliefFunction({body})"


# -- combination ----------------------------------------------------------------------
def _check_same_frame(b1: BeliefFunction, b2: BeliefFunction) -> None:
    if set(b1.frame) != set(b2.frame):
        raise InvalidInputError(f"belief functions on different frames: {b1.frame} vs {b2.frame}")


def conflict(b1: BeliefFunction, b2: BeliefFunction) -> float:
    """Dempster's conflict ``K = sum_{q1 ∩ q2 = ∅} b1(q1) b2(q2)``."""
    _check_same_frame(b1, b2)
    return math.fsum(
        m1 * m2 for q1, m1 in b1.masses.items() for q2, m2 in b2.masses.items() if not q1 & q2
    )


def dempster_combine(b1: BeliefFunction, b2: BeliefFunction) -> BeliefFunction:
    """Dempster's rule: ``b(A) = sum_{q1 ∩ q2 = A} b1(q1) b2(q2) / (1 - K)``.

    Commutative and associative; the vacuous belief is neutral.

    Raises:
        TotalConflictError: ``K = 1`` (the two bodies of evidence are incompatible).
        InvalidInputError: the frames differ.
    """
    _check_same_frame(b1, b2)
    out: dict[frozenset, float] = {}
    k = 0.0
    for q1, m1 in b1.masses.items():
        for q2, m2 in b2.masses.items():
            q = q1 & q2
            if q:
                out[q] = out.get(q, 0.0) + m1 * m2
            else:
                k += m1 * m2
    if k >= 1.0 - TOTAL_CONFLICT_TOL or not out:
        raise TotalConflictError(
            "total conflict (K = 1): the two belief functions have no compatible focal "
            "elements; discount one of them (discount(b, reliability<1)) before combining"
        )
    scale = 1.0 / math.fsum(out.values())
    return BeliefFunction(b1.frame, {q: m * scale for q, m in out.items()})


def combine_all(beliefs: Iterable[BeliefFunction]) -> BeliefFunction:
    """Dempster-combine a non-empty sequence of belief functions, left to right."""
    beliefs = list(beliefs)
    if not beliefs:
        raise InvalidInputError("combine_all needs at least one belief function")
    out = beliefs[0]
    for b in beliefs[1:]:
        out = dempster_combine(out, b)
    return out


def discount(b: BeliefFunction, reliability: float) -> BeliefFunction:
    """Shafer's discounting: ``b'(q) = r b(q)`` for ``q ≠ Θ``, ``b'(Θ) = 1 - r + r b(Θ)``.

    Args:
        reliability: ``r`` in [0, 1]; 1 keeps ``b``, 0 gives the vacuous belief.
    """
    r = float(reliability)
    if not (0.0 <= r <= 1.0):
        raise InvalidInputError(f"reliability {reliability} is outside [0, 1]")
    theta = b.theta
    out = {q: r * m for q, m in b.masses.items() if q != theta}
    out[theta] = 1.0 - r + r * b.masses.get(theta, 0.0)
    return BeliefFunction(b.frame, out)


# -- minimum-entropy disambiguation ---------------------------------------------------
Shares = Mapping[frozenset, Mapping[str, float]]


def default_shares(b: BeliefFunction) -> dict[frozenset, dict[str, float]]:
    """Shares of each composite element, proportional to the classes' singleton masses."""
    shares: dict[frozenset, dict[str, float]] = {}
    for q in b.composite_elements():
        own = {w: b.masses.get(frozenset([w]), 0.0) for w in q}
        total = math.fsum(own.values())
        shares[q] = {w: (own[w] / total if total > 0 else 1.0 / len(q)) for w in q}
    return shares


def _plogp(p: float) -> float:
    return -p * math.log10(p) if p > 0.0 else 0.0


def class_entropy(b: BeliefFunction, shares: Shares | None = None) -> dict[str, float]:
    """Class entropy ``h(w)`` of every class in the frame (reach paper §2.1.1, log10).

    Args:
        b: the classifier output.
        shares: ``shares[q][w]`` = class ``w``'s share inside composite element ``q``.
            Elements missing from ``shares`` get :func:`default_shares`. Each element's
            shares must be non-negative, cover exactly the classes of ``q`` and sum to 1.

    Returns:
        class name → entropy (>= 0). Lower is more certain.
    """
    given = {frozenset(q): dict(s) for q, s in (shares or {}).items()}
    fallback = default_shares(b)
    theta = b.theta
    h = dict.fromkeys(b.frame, 0.0)
    for q, m in b.masses.items():
        if q == theta:
            continue
        for w in q:
            h[w] += _plogp(m)
        if len(q) > 1:
            s = given.get(q, fallback[q])
            if set(s) != set(q):
                raise InvalidInputError(f"shares for {sorted(q)} name {sorted(s)}; need exactly {sorted(q)}")
            if any(v < 0 for v in s.values()) or abs(math.fsum(s.values()) - 1.0) > MASS_SUM_TOL:
                raise InvalidInputError(f"shares for {sorted(q)} must be >= 0 and sum to 1, got {s}")
            for w in q:
                h[w] += _plogp(float(s[w]))
    return h


@dataclass(frozen=True)
class Disambiguation:
    """Result of :func:`disambiguate`: the chosen class and every class entropy."""

    label: str
    entropies: dict[str, float]


def disambiguate(
    b: BeliefFunction, shares: Shares | None = None, *, min_support_ratio: float = 0.5
) -> Disambiguation:
    """Map a belief function to one class: the one of minimum class entropy.

    ``-p log p`` is not monotone in ``p`` (it falls again below ``p = 1/e``), so a class
    with a tiny mass would have a tiny entropy and win. Candidates are therefore only
    the classes whose committed support ``c(w) = sum_{q ∋ w, q ≠ Θ} b(q)`` is at least
    ``min_support_ratio`` times the largest one (the paper's example has supports
    .27/.35/.40, all candidates at the default 0.5). With only the vacuous belief every
    class is a candidate. Ties go to the larger support, then to frame order.

    Args:
        min_support_ratio: in [0, 1]; 0 gives the paper's plain minimum over all classes.
    """
    if not (0.0 <= min_support_ratio <= 1.0):
        raise InvalidInputError(f"min_support_ratio {min_support_ratio} is outside [0, 1]")
    h = class_entropy(b, shares)
    support = dict.fromkeys(b.frame, 0.0)
    for q, m in b.masses.items():
        if q != b.theta:
            for w in q:
                support[w] += m
    best = max(support.values())
    candidates = [w for w in b.frame if best == 0.0 or support[w] >= min_support_ratio * best]
    label = min(candidates, key=lambda w: (round(h[w], 12), -support[w], b.frame.index(w)))
    return Disambiguation(label=label, entropies=h)
