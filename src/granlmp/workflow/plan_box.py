"""The planner's box: the number of particles N chosen with the finite-size box term.

The box term (:func:`granlmp.theory.finite_size.finite_size_term`, docs/finite-size.md)
biases D* by a relative amount that no number of replicas removes. In d = 3 it is
negative in small boxes (the elastic 1/L deficit) and, in the cooling state, grows
positive toward the shear-instability length, so the largest box the homogeneity rule
allows is often where it is largest. The rule here evaluates the theory term (first-Sonine
D*, the planned default fit window and sample interval; no simulation, about 10 ms a box)
for a grid of boxes between the smallest trusted box and the cap, and takes the smallest N
whose term, with its transport-coefficient uncertainty, is at most ``box_share`` of the
target (:func:`choose_box`).

Why the smallest such N: with every particle tagged the relative spread of D* between
replicas is sigma_1 ~ c/sqrt(N) (measured, docs/error-budget.md), so B replicas reach the
statistical error t_B c/sqrt(N B) and the CPU to reach a given statistical error,
B x (c0 + c1 N), is N-independent except for the per-replica constant c0 and the
``min_replicas`` floor: where the floor binds (a modest target), a smaller box is
proportionally cheaper, elsewhere it costs the same (48-replica probes at packing 0.1,
alpha = 1: sigma_1 sqrt(N) = 0.61 ± 0.06 at N = 365, 0.65 ± 0.07 at N = 2000). A smaller
box is therefore never dearer by more than the per-replica constant, and the box term
decides. For impurities the same holds roughly, as the dilute count grows with N. The
smallest box also has k_min lambda <= 0.5: beyond, the measured box series depart from the
theory by factors 1.5-2.5, and the rule would rest on the theory where it is least reliable.

Example
-------
>>> c = choose_box([100, 200, 400], [-0.03, -0.012, -0.004], target=0.03)
>>> c.n_particles, c.rule
(200, 'term')
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from granlmp.scene import MIN_BOX_DIAMETERS
from granlmp.theory import number_density
from granlmp.theory.contact import chi


@dataclass(frozen=True)
class BoxChoice:
    """The chosen N, the rule that chose it and the theory box term at it and at the cap.

    ``rule``: ``"term"`` (the smallest N whose term leaves room for the target),
    ``"smallest_term"`` (no candidate does: the one with the smallest term),
    ``"no_term"`` (no box term is assessed, as in d = 2: the largest box), ``"cap"`` (the
    rule switched off, ``PlanRules.box_rule = "cap"``: the largest box).
    ``term``/``term_err`` and ``term_cap``/``term_cap_err`` are relative to D* (None where
    not assessed).
    """

    n_particles: int
    n_cap: int
    rule: str
    term: float | None
    term_err: float | None
    term_cap: float | None
    term_cap_err: float | None
    #: the largest |term| the rule admits: box_share x target
    allowed: float

    def note(self) -> str:
        """One line for the plan's notes: which N, why, and the term at N and at the cap."""
        def t(v: float | None, e: float | None) -> str:
            return "not assessed" if v is None else f"{v:+.2%} ± {e or 0.0:.2%}"

        at = f"theory box term {t(self.term, self.term_err)} at N = {self.n_particles}, " \
             f"{t(self.term_cap, self.term_cap_err)} at the cap N = {self.n_cap}"
        if self.rule == "term":
            why = f"the smallest box whose box term is within {self.allowed:.2%}"
        elif self.rule == "smallest_term":
            why = f"no box keeps the box term within {self.allowed:.2%}: the box with " \
                  "the smallest term"
        elif self.rule == "no_term":
            why = "the largest box, as no box term is assessed (d = 2 has no " \
                  "infinite-box limit)"
        else:
            why = "the largest box (box rule 'cap')"
        return f"N = {self.n_particles}: {why}; {at}"


def mean_free_path(dim: int, packing_fraction: float) -> float:
    """Enskog mean free path lambda = 1/(sqrt2 n S chi), S = pi sigma^2 (d = 3) or 2 sigma
    (d = 2) the collision cross-section."""
    cross = math.pi if dim == 3 else 2.0
    return 1.0 / (math.sqrt(2.0) * number_density(dim, packing_fraction) * cross
                  * chi(dim, packing_fraction))


def smallest_box(dim: int, packing_fraction: float, size_ratio: float = 1.0,
                 max_kmin_lambda: float = math.inf) -> int:
    """The smallest N the rule considers: the validator's box of 5 diameters (of the larger
    species), and a box whose smallest wavevector times the mean free path is at most
    ``max_kmin_lambda`` (beyond, the Navier-Stokes mode rates of the box term fail:
    docs/finite-size.md)."""
    nd = number_density(dim, packing_fraction)
    side = MIN_BOX_DIAMETERS * max(1.0, size_ratio)
    if math.isfinite(max_kmin_lambda) and max_kmin_lambda > 0:
        side = max(side, 2.0 * math.pi * mean_free_path(dim, packing_fraction)
                   / max_kmin_lambda)
    return math.ceil(nd * side**dim)


def box_candidates(n_min: int, n_cap: int, k: int) -> list[int]:
    """``k`` particle numbers from ``n_min`` to ``n_cap`` (both included), geometric in the
    box side, distinct and ascending; [n_cap] when n_cap <= n_min."""
    if n_cap <= n_min or k < 2:
        return [n_cap]
    ratio = n_cap / n_min
    out = sorted({round(n_min * ratio ** (i / (k - 1))) for i in range(k)})
    return out


def choose_box(candidates: Sequence[int], terms: Sequence[tuple[float, float] | float | None],
               target: float, box_share: float = 0.5) -> BoxChoice:
    """The smallest candidate N whose box term is at most ``box_share`` x ``target``, else
    the candidate with the smallest term, else (no term assessed) the largest N.

    ``candidates`` ascending, the last one the cap; ``terms[i]`` the relative box term of
    candidate i as (term, uncertainty), a bare term, or None (not assessed). The size
    compared is the term and its uncertainty in quadrature: a box is taken only where the
    theory says the term is small and knows it to be small (near the zero of the
    cooling-state term the uncertainty dominates). With box_share = 0.5 the term leaves
    sqrt(1 - 0.25) = 87% of the target, in quadrature, for the statistics and the other
    systematic terms.

    >>> choose_box([100, 200], [None, None], 0.01).rule
    'no_term'
    """
    if not candidates or len(candidates) != len(terms):
        raise ValueError("choose_box: one term per candidate, at least one candidate")
    pairs = [None if t is None else (t, 0.0) if isinstance(t, (int, float)) else t
             for t in terms]
    allowed = box_share * target
    cap, cap_t = candidates[-1], pairs[-1]

    def make(i: int | None, rule: str) -> BoxChoice:
        t = None if i is None else pairs[i]
        return BoxChoice(n_particles=cap if i is None else candidates[i], n_cap=cap,
                         rule=rule, term=None if t is None else float(t[0]),
                         term_err=None if t is None else float(t[1]),
                         term_cap=None if cap_t is None else float(cap_t[0]),
                         term_cap_err=None if cap_t is None else float(cap_t[1]),
                         allowed=allowed)

    size = [math.inf if p is None or not math.isfinite(math.hypot(*p)) else math.hypot(*p)
            for p in pairs]
    if all(s == math.inf for s in size):
        return make(None, "no_term")
    for i, s in enumerate(size):
        if s <= allowed:
            return make(i, "term")
    return make(min(range(len(size)), key=lambda i: (size[i], -i)), "smallest_term")


def theory_terms(template: Any, candidates: Sequence[int]) -> list[tuple[float, float] | None]:
    """The relative theory box term (first-Sonine D*, the default fit window, the Scene's
    sample interval) of ``template`` with each candidate N; None where not assessed."""
    from granlmp.theory.finite_size import finite_size_term

    out: list[tuple[float, float] | None] = []
    for n in candidates:
        try:
            out.append(finite_size_term(template.replace(n_particles=int(n))))
        except ValueError:  # a window too short for the mode sum
            out.append(None)
    return out


def box_for_target(template: Any, n_cap: int, target: float, box_share: float = 0.5,
                   k: int = 16, max_kmin_lambda: float = 0.5, rule: str = "term") -> BoxChoice:
    """:func:`choose_box` over :func:`box_candidates` from :func:`smallest_box` to
    ``n_cap`` with the theory terms of ``template`` (a Scene: state, s_max, sample
    interval). d = 2 has no box term: the cap, rule ``"no_term"``; ``rule = "cap"``
    keeps the cap and reports its term."""
    if rule not in ("term", "cap"):
        raise ValueError(f"box_rule: must be 'term' or 'cap', got {rule!r}")
    if template.dim != 3:
        return choose_box([n_cap], [None], target, box_share)
    if rule == "cap":
        c = choose_box([n_cap], theory_terms(template, [n_cap]), target, box_share)
        return c if c.rule == "no_term" else dataclasses.replace(c, rule="cap")
    n_min = min(n_cap, smallest_box(3, template.packing_fraction, template.size_ratio,
                                    max_kmin_lambda))
    cands = box_candidates(n_min, n_cap, k)
    return choose_box(cands, theory_terms(template, cands), target, box_share)
