"""Comparison policies of the paper's inspection table, as distributions over lattice views.

A policy here maps a triggered trial (a deficit at a current view) to a probability distribution
over the K lattice views; the evaluation scores the expectation of the grade under it, which is how
the paper averages: Uniform Non-current View "averages the five alternatives when triggered",
Minimum-Cost View "averages minimum-cost ties". Deterministic policies put mass 1 on one view.

* :func:`current_view` - stay (mass 1 on the current view);
* :func:`uniform_noncurrent` - uniform over the views other than the current one;
* :func:`minimum_cost` - uniform over the non-current views of least motion cost d (Eq. view_score);
* :func:`claim_prior` - the claim-conditioned prior: Eq. view_score with the policy's requirements
  R(c,q) and the KB's counterfactual compatibility, but without relative evidence-change
  supervision (pi uniform, A = 1) and without clause screening; it moves to the highest-scoring view
  when that score reaches tau^V (ties averaged) and stays otherwise. With a uniform pi, every
  neighbour along a token direction gets the same reveal, so on a regular lattice this baseline
  tends to the trigger-gated cheapest move; that is what the paper's variant without
  evidence-change records can know.
* :func:`most_visible` - no learned preference: uniform over the non-current views the line-of-sight
  prediction (``inspection.visibility``) rates most visible; without a prediction, uniform over the
  non-current views. It reads the current depth, as INSPECT's extension does, never a candidate.
* :func:`selector_choice` - any :class:`~inspection.selection.ViewSelector` decision (acquire -> its
  view, stay/defer -> the current view).

None of these reads a candidate image or a grade: they see the request and the lattice only.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from inspection.preferences import ViewPreferences, neutral_correction, uniform_action_policy
from inspection.selection import SelectionConfig, SelectionRequest, ViewSelection, ViewSelector, motion_cost

__all__ = [
    "ClaimPriorPreferences",
    "claim_prior",
    "claim_prior_selector",
    "current_view",
    "minimum_cost",
    "most_visible",
    "selector_choice",
    "uniform_noncurrent",
]


def current_view(k: int, current: int) -> np.ndarray:
    p = np.zeros(k)
    p[current] = 1.0
    return p


def uniform_noncurrent(k: int, current: int) -> np.ndarray:
    if k == 1:
        return current_view(k, current)
    p = np.full(k, 1.0 / (k - 1))
    p[current] = 0.0
    return p


def minimum_cost(
    yaw_deg: np.ndarray, elevation_deg: np.ndarray, current: int, tol: float = 1e-9
) -> np.ndarray:
    k = len(yaw_deg)
    if k == 1:
        return current_view(k, current)
    d_yaw = (np.asarray(yaw_deg) - yaw_deg[current] + 180.0) % 360.0 - 180.0
    cost = motion_cost(d_yaw, np.asarray(elevation_deg) - elevation_deg[current])
    cost[current] = np.inf
    ties = cost <= cost.min() + tol
    return ties / ties.sum()


class ClaimPriorPreferences:
    """The wrapped policy's R(c,q) with uniform pi and no geometric correction."""

    def __init__(self, base: ViewPreferences) -> None:
        self.base = base

    def requirement(self, claim: str, role: str) -> float:
        return self.base.requirement(claim, role)

    def action_policy(self, claim: str, role: str) -> Mapping[str, float]:
        return uniform_action_policy()

    def reveal_correction(
        self,
        claim: str,
        role: str,
        family_weights: Mapping[str, float],
        d_azimuth_rad: np.ndarray,
        d_elevation_rad: np.ndarray,
        quality: float = 1.0,
    ) -> tuple[np.ndarray, np.ndarray]:
        return neutral_correction(d_azimuth_rad)


def claim_prior(selector: ViewSelector, req: SelectionRequest, tol: float = 1e-9) -> np.ndarray:
    """Distribution of the claim-conditioned prior; ``selector`` must use :class:`ClaimPriorPreferences`
    and a config with ``clause_screening=False`` (see :func:`claim_prior_selector`)."""
    sel = selector.select(req)
    k = len(selector.candidates)
    current = sel.view_index if sel.action != "acquire" else selector.displacement(req)[2]
    scores = np.where(np.isfinite(sel.scores), sel.scores, -np.inf)
    top = scores.max()
    if current is None:
        current = int(np.argmin(sel.cost))
    if not np.isfinite(top) or top < selector.config.tau_view:
        return current_view(k, current)
    ties = scores >= top - tol
    return ties / ties.sum()


def claim_prior_selector(selector: ViewSelector) -> ViewSelector:
    """A selector for :func:`claim_prior` built from the full method's selector."""
    cfg: SelectionConfig = selector.config.model_copy(update={"clause_screening": False})
    return ViewSelector(selector.kb, ClaimPriorPreferences(selector.preferences), selector.candidates, cfg)


def most_visible(k: int, current: int, visibility: np.ndarray | None, tol: float = 1e-9) -> np.ndarray:
    """Uniform over the non-current views of highest predicted visible share (ties averaged)."""
    if visibility is None or k == 1:
        return uniform_noncurrent(k, current)
    share = np.asarray(visibility, dtype=float).reshape(k).copy()
    share[current] = -np.inf
    top = share >= share.max() - tol
    return top / top.sum()


def selector_choice(selection: ViewSelection, k: int, current: int) -> np.ndarray:
    if selection.action == "acquire" and selection.view_index is not None:
        return current_view(k, selection.view_index)
    return current_view(k, current)
