"""One-step lattice replay (paper: Experiments, Assistant-to-Robot View Selection).

For every evaluated setup and every start view V_t:

1. the start view's image goes through the live path - perception, evidence, the shared verifier
   and, when the claim stays insufficient, the deficit (``analyze``, supplied by the caller because
   ``inspection`` must not import the assistant); the trial is *triggered* when a deficit is raised;
2. every policy turns the deficit into a distribution over lattice views (baselines average as in
   the paper; deterministic selectors put mass 1 on their choice; untriggered trials stay);
3. only then does the scorer read the setup's grades: Utility = E[grade], Verifiable@1 =
   P[grade = 2]; the oracle takes the best grade;
4. the full method's acquired view is re-verified (``analyze`` on that image, after the choice) and
   the verdict compared with the setup's truth.

The hidden-candidate rule is structural: :class:`LatticeSetup` keeps candidate images and grades in
a :class:`HiddenViews` that hands out the start view's observation to the policy stage and
everything else only to the scorer stage; its access log lets a test check the order.

The record-budget sweep (paper Fig. event_budget) re-scores the full method with the discrete
motion supervision cut to subsets of its motion-role records, requirements and geometry fixed:
budgets 0, 25, 50, 75 and 100 % of the records, five random orderings for the intermediate budgets
and one run per endpoint. A policy takes part through either ``record_budget`` (int) plus
``with_record_budget(n, order) -> ViewPreferences``, or, duck-typed on the learned artifact, an
``artifact`` whose ``records`` carry ``action_family`` (a record outside the subset keeps its
geometric and requirement weight but loses its family, i.e. its action count) and a constructor
``type(policy)(artifact, policy.switches)``. Any other policy gives the single full-budget point,
plotted at records = -1.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np

from inspection.baselines import (
    claim_prior,
    claim_prior_selector,
    current_view,
    minimum_cost,
    most_visible,
    selector_choice,
    uniform_noncurrent,
)
from inspection.preferences import PreferenceSwitches, ViewPreferences, ablate
from inspection.selection import SelectionConfig, SelectionRequest, ViewSelector
from inspection.visibility import LineOfSightVisibility, ViewVisibility
from kb import TaskKB
from protocols import CameraGeometry, ClaimDeficit, ClaimStatus, LatticeSpec

__all__ = [
    "ABLATIONS",
    "POLICIES",
    "Analysis",
    "EvaluationReport",
    "HiddenViews",
    "LatticeSetup",
    "ViewObservation",
    "evaluate_lattice",
]

POLICIES = ("current_view", "uniform_noncurrent", "minimum_cost", "claim_prior", "inspect", "oracle")
_Switch = (
    PreferenceSwitches
    | Literal[
        "no_clause_screening",
        "no_line_of_sight_reveal",
        "no_current_geometry",
        "no_geometric_policy",
        "no_normalised_reach",
        "line_of_sight_only",
    ]
)
ABLATIONS: Mapping[str, _Switch] = {
    "no_transfer_filtering": PreferenceSwitches(transfer_filtering=False),
    "no_object_centred_calibration": PreferenceSwitches(object_centred_calibration=False),
    "no_clause_screening": "no_clause_screening",
    # the paper's selector: F_kq from the line-of-sight prediction in the preservation loss only
    "no_line_of_sight_reveal": "no_line_of_sight_reveal",
    # no current geometry at all: F_kq = 1 ("unavailable geometry")
    "no_current_geometry": "no_current_geometry",
    # line of sight in F_kq, G and L_hat, but the learned action policy not conditioned on it
    "no_geometric_policy": "no_geometric_policy",
    # line of sight as above, with the paper's reach in G_{t,k} (not relative to the best-reached view)
    "no_normalised_reach": "no_normalised_reach",
    # no learned preference at all: the candidate the line of sight rates most visible (ties
    # averaged); the geometry's own share of INSPECT's result
    "line_of_sight_only": "line_of_sight_only",
    "no_requirement_weighting": PreferenceSwitches(requirement_weighting=False),
    "no_claim_and_claim_role_counts": PreferenceSwitches(conditional_counts=False),
}


@dataclass(frozen=True)
class ViewObservation:
    image: bytes
    camera: CameraGeometry
    depth: np.ndarray | None = None  # metres, NaN = no return; the current view's geometry only


@dataclass(frozen=True)
class Analysis:
    """The live path's outcome on one image: the verifier's state and the deficit it raised."""

    state: ClaimStatus
    deficit: ClaimDeficit | None


class AnalyzeImage(Protocol):
    def __call__(self, image: bytes, camera: CameraGeometry, claim: str) -> Analysis: ...


class HiddenViews:
    """Images and grades of one setup's views, with an access log (stage, what, view index)."""

    def __init__(self, views: Sequence[ViewObservation], grades: Sequence[int]) -> None:
        if len(views) != len(grades):
            raise ValueError("one grade per view")
        self._views = tuple(views)
        self._grades = np.asarray(grades, dtype=int)
        self.log: list[tuple[str, str, int]] = []

    def __len__(self) -> int:
        return len(self._views)

    def start_view(self, k: int) -> ViewObservation:
        self.log.append(("select", "image", k))
        return self._views[k]

    def acquired_view(self, k: int) -> ViewObservation:
        self.log.append(("score", "image", k))
        return self._views[k]

    def grades(self) -> np.ndarray:
        self.log.append(("score", "grades", -1))
        return self._grades.copy()


@dataclass(frozen=True)
class LatticeSetup:
    id: str
    claim: str
    outcome: Literal["supported", "contradicted"]
    views: HiddenViews


@dataclass
class EvaluationReport:
    n_setups: int
    n_trials: int
    triggered: int
    policies: dict[str, dict[str, float]]
    components: dict[str, dict[str, float]]
    paired: dict[str, int]
    reverification: dict[str, int]
    budget_sweep: list[dict[str, float]]
    trials: list[dict[str, Any]] = field(default_factory=list)


def _request(deficit: ClaimDeficit, current: str, sight: ViewVisibility | None = None) -> SelectionRequest:
    return SelectionRequest(
        claim=deficit.claim,
        missing_roles=deficit.missing_roles,
        role_scores=deficit.role_scores,
        family=deficit.counterfactual_family,
        current_view=current,
        view_visibility=None if sight is None else sight.candidates,
        current_visibility=None if sight is None else sight.current,
    )


def _line_of_sight(
    visibility: LineOfSightVisibility | None, obs: ViewObservation, deficit: ClaimDeficit
) -> ViewVisibility | None:
    """The start view's line-of-sight prediction: its depth, its pose and the deficit's region."""
    region = deficit.evidence.region
    if visibility is None or obs.depth is None or region is None:
        return None
    return visibility.predict(obs.depth, obs.camera, region)


def _score(p: np.ndarray, grades: np.ndarray) -> tuple[float, float]:
    return float(p @ grades), float(p @ (grades == 2))


def evaluate_lattice(
    kb: TaskKB,
    lattice: LatticeSpec,
    setups: Sequence[LatticeSetup],
    analyze: AnalyzeImage,
    preferences: ViewPreferences,
    config: SelectionConfig = SelectionConfig(),
    budgets: Sequence[int] | None = None,
    budget_orders: int = 5,
    progress: Callable[[int], None] | None = None,
    visibility: LineOfSightVisibility | None = None,
) -> EvaluationReport:
    k = len(lattice.views)
    yaw = np.array([v.yaw_deg for v in lattice.views])
    el = np.array([v.elevation_deg for v in lattice.views])
    inspect = ViewSelector(kb, preferences, lattice, config)
    prior = claim_prior_selector(inspect)
    variants: dict[str, ViewSelector] = {}
    for name, switch in ABLATIONS.items():
        if switch == "no_clause_screening":
            variants[name] = ViewSelector(
                kb, preferences, lattice, config.model_copy(update={"clause_screening": False})
            )
        elif switch == "no_line_of_sight_reveal":
            variants[name] = ViewSelector(
                kb, preferences, lattice, config.model_copy(update={"line_of_sight": False})
            )
        elif switch == "no_geometric_policy":
            variants[name] = ViewSelector(
                kb, preferences, lattice, config.model_copy(update={"geometric_policy": False})
            )
        elif switch == "no_normalised_reach":
            variants[name] = ViewSelector(
                kb, preferences, lattice, config.model_copy(update={"normalised_reach": False})
            )
        elif switch == "line_of_sight_only":
            continue  # not a selector: the baseline most_visible, below
        elif switch == "no_current_geometry":
            variants[name] = inspect
        else:
            assert isinstance(switch, PreferenceSwitches)
            variants[name] = ViewSelector(kb, ablate(preferences, switch), lattice, config)
    sweep_selectors = _budget_selectors(kb, preferences, lattice, config, budgets, budget_orders)

    sums = {p: np.zeros(2) for p in POLICIES}
    comp = {p: np.zeros(2) for p in [*ABLATIONS, "inspect"]}
    sweep = {key: np.zeros(2) for key in sweep_selectors}
    per_setup: dict[str, list[float]] = {}
    rever = {"moved": 0, "correct_commitment": 0, "incorrect_commitment": 0, "continued_abstention": 0,
             "stayed_or_deferred": 0}  # fmt: skip
    trials: list[dict[str, Any]] = []
    triggered = 0
    for setup in setups:
        views = setup.views
        if len(views) != k:
            raise ValueError(f"setup {setup.id} has {len(views)} views, the lattice {k}")
        for start in range(k):
            # -- policy stage: the start view only ---------------------------------------------------
            obs = views.start_view(start)
            analysis = analyze(obs.image, obs.camera, setup.claim)
            dists: dict[str, np.ndarray] = {}
            chosen: int | None = None
            if analysis.deficit is None:
                for p in POLICIES:
                    dists[p] = current_view(k, start)
                for p in ABLATIONS:
                    dists[p] = current_view(k, start)
                sweep_d = {key: current_view(k, start) for key in sweep_selectors}
            else:
                triggered += 1
                sight = _line_of_sight(visibility, obs, analysis.deficit)
                req = _request(analysis.deficit, lattice.views[start].id, sight)
                blind = _request(analysis.deficit, lattice.views[start].id)
                dists["current_view"] = current_view(k, start)
                dists["uniform_noncurrent"] = uniform_noncurrent(k, start)
                dists["minimum_cost"] = minimum_cost(yaw, el, start)
                dists["claim_prior"] = claim_prior(prior, blind)
                sel = inspect.select(req)
                dists["inspect"] = selector_choice(sel, k, start)
                chosen = sel.view_index if sel.action == "acquire" else None
                dists["line_of_sight_only"] = most_visible(
                    k, start, None if sight is None else sight.candidates
                )
                for name, s in variants.items():
                    r = blind if ABLATIONS[name] == "no_current_geometry" else req
                    dists[name] = selector_choice(s.select(r), k, start)
                sweep_d = {
                    key: selector_choice(s.select(req), k, start) for key, s in sweep_selectors.items()
                }
            # -- scoring stage: grades and the acquired image, after every choice -------------------
            grades = views.grades()
            oracle = current_view(k, int(np.argmax(grades)))
            dists["oracle"] = oracle
            row: dict[str, Any] = {"setup": setup.id, "claim": setup.claim, "start": lattice.views[start].id,
                                   "state": analysis.state, "triggered": analysis.deficit is not None,
                                   "grades": grades.tolist()}  # fmt: skip
            for p in POLICIES:
                u, v = _score(dists[p], grades)
                sums[p] += (u, v)
                row[p] = u
            for p in [*ABLATIONS, "inspect"]:
                comp[p] += _score(dists[p], grades)
            for key, d in sweep_d.items():
                sweep[key] += _score(d, grades)
            per_setup.setdefault(setup.id, []).append(row["inspect"] - row["current_view"])
            if chosen is not None:
                rever["moved"] += 1
                acquired = views.acquired_view(chosen)
                after = analyze(acquired.image, acquired.camera, setup.claim)
                row["inspect_view"] = lattice.views[chosen].id
                row["reverified"] = after.state
                if after.state == "insufficient":
                    rever["continued_abstention"] += 1
                elif after.state == setup.outcome:
                    rever["correct_commitment"] += 1
                else:
                    rever["incorrect_commitment"] += 1
            elif analysis.deficit is not None:
                rever["stayed_or_deferred"] += 1
            trials.append(row)
        if progress is not None:
            progress(1)
    n = max(1, len(trials))
    gains = [float(np.mean(g)) for g in per_setup.values()]
    eps = 1e-9
    return EvaluationReport(
        n_setups=len(setups),
        n_trials=len(trials),
        triggered=triggered,
        policies={p: {"utility": s[0] / n, "verifiable_at_1": s[1] / n} for p, s in sums.items()},
        components={p: {"utility": s[0] / n, "verifiable_at_1": s[1] / n} for p, s in comp.items()},
        paired={
            "improved": sum(g > eps for g in gains),
            "tied": sum(abs(g) <= eps for g in gains),
            "worse": sum(g < -eps for g in gains),
        },
        reverification=rever,
        budget_sweep=[
            {
                "records": float(key[0]),
                "order": float(key[1]),
                "utility": s[0] / n,
                "verifiable_at_1": s[1] / n,
            }
            for key, s in sweep.items()
        ],
        trials=trials,
    )


def _budget_selectors(
    kb: TaskKB,
    prefs: ViewPreferences,
    lattice: LatticeSpec,
    config: SelectionConfig,
    budgets: Sequence[int] | None,
    orders: int,
) -> dict[tuple[int, int], ViewSelector]:
    total, make = _budget_maker(prefs)
    if make is None:
        return {(total, 0): ViewSelector(kb, prefs, lattice, config)}
    if budgets is None:
        budgets = sorted({0, *(round(total * f) for f in (0.25, 0.5, 0.75)), total})
    out: dict[tuple[int, int], ViewSelector] = {}
    for b in budgets:
        n_orders = 1 if b in (0, total) else orders  # one distinct run per endpoint (paper)
        for o in range(n_orders):
            out[(int(b), o)] = ViewSelector(kb, make(int(b), o), lattice, config)
    return out


def _budget_maker(prefs: ViewPreferences) -> tuple[int, Callable[[int, int], ViewPreferences] | None]:
    make = getattr(prefs, "with_record_budget", None)
    total = getattr(prefs, "record_budget", None)
    if callable(make) and isinstance(total, int):
        return total, make
    artifact = getattr(prefs, "artifact", None)
    records = getattr(artifact, "records", None)
    if artifact is None or not isinstance(records, list) or not hasattr(artifact, "model_copy"):
        return -1, None
    motion = [i for i, r in enumerate(records) if getattr(r, "action_family", None) is not None]

    def subset(n: int, order: int) -> ViewPreferences:
        keep = set(np.random.default_rng([order, n]).permutation(motion)[:n].tolist())
        cut = [r if (i in keep or i not in motion) else r.model_copy(update={"action_family": None})
               for i, r in enumerate(records)]  # fmt: skip
        return type(prefs)(artifact.model_copy(update={"records": cut}), getattr(prefs, "switches", None))  # type: ignore[call-arg]

    return len(motion), subset
