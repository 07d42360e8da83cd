"""One-step fixed-lattice view selection (paper: Fixed-Lattice Robot Inspection).

Given a claim deficit (missing-role weights M_t(c,q), role scores e_tq, counterfactual family) and
the current camera direction, score every candidate lattice view without seeing its image:

* B_t(c,q) = R(c,q) M_t(c,q) Hbar_t(c,q), G_{t,k}(q) = A_{t,k}(q) sum_dv pi(dv|c,q) kappa(dv, D_tk),
  S_view(V_k) = sum_q B_t G_{t,k} - lambda_d d(V_t, V_k)                         (Eq. view_score)
* predicted evidence nu_{k,q} from the current evidence, the action concentration zeta and the
  normalised reveal L_hat                                                       (Eq. role_projection)
* clause screening D(c, V_k): weighted complement within a clause, weighted geometric mean across
  clauses                                                                       (Eq. decidability)
* acquire the first candidate in S_view order with S_view >= tau^V and
  D(c,V_k) - D(c,V_t) - lambda_d d > tau^V; otherwise stay or defer.

Everything is vectorised over the K candidates (one numpy pass per role), so the same code serves
the six-view reference lattice and dense candidate sets.

Choices where the paper leaves room (each is tested):

* omega_f (counterfactual-category weights) are the claim's KB counterfactual families, weighted by
  how many counterfactuals name each family and normalised; a claim without counterfactuals gets
  J_t = 1 for every role (no category information, neutral).
* v_{t,q} = clip(e_tq / 0.65) from the deficit's role scores (0.65 = the role threshold of M_t);
  a role without a score takes 1 - M_t(c,q), and M_t = 1 - v_{t,q} for a role without a weight.
* The displacement to a candidate is the wrapped object-centred azimuth change and the elevation
  change; kappa of the zero displacement (the current view itself) is 0, and the current view is not
  a candidate when it belongs to the lattice (a camera within ``snap_deg`` of a view is at it).
* F_kq (predicted candidate-to-current role visibility) defaults to 1 ("unavailable geometry").
  Given a line-of-sight prediction (``inspection.visibility``: the claim region's visible share from
  each candidate, from the current depth), F_kq = rho_k / rho_t for every role, rho the readable
  share below (an occluder hides the region, whatever the role).
* Extension beyond the paper (``SelectionConfig.line_of_sight``, on by default, ablated in the
  evaluation). The paper's F_kq enters only the preservation loss, which protects evidence already
  seen; when the current view shows little, it cannot tell a view whose line of sight a hand blocks
  from a clear one, and the learned direction alone picks the blocked view. So, given a
  line-of-sight prediction:

  - a region is read only when enough of it is seen: the visible share s_k becomes a readable
    share rho_k = clip((s_k - s_0) / (1 - s_0), 0, 1), s_0 = ``readable_share`` (0.5: half a
    region reads nothing); F_kq = rho_k / rho_t;
  - rho_k^p (p below) scales the candidate's predicted reveal, G_{t,k}(q) and L_hat_kq;
  - the action policy is conditioned on the current geometry (``geometric_policy``): pi'(dv|c,q)
    is proportional to pi(dv|c,q) rho(dv), rho(dv) the kappa-weighted readable share of the views
    in direction dv; pi' replaces pi in the reach sum of Eq. view_score, in L_kq and in the action
    concentration zeta of Eq. role_projection. A direction the geometry rules out loses its mass,
    and a policy the traces left diffuse concentrates on the directions still open, so the screen
    of Eq. decidability trusts its predicted reveal as much as the two sources together warrant.
    With every view clear, pi' = pi (it is conditioned on rho_k^p);
  - the reach in G_{t,k}(q) is taken relative to the role's best-reached candidate,
    sum_dv pi' kappa / max_k sum_dv pi' kappa (``normalised_reach``), as L_hat already is in Eq.
    role_projection, and the readable share enters the reveal as rho_k^p, p = ``sight_power``.
    The paper's reach is a probability mass spread over eight directions and falls fast with
    kappa^4, so next to lambda_d d it made the nearest open view win whatever the geometry said:
    among candidates the line of sight rates alike, the selector's pick was the cheapest, and the
    cheapest was the worst (mean grade 1.42 against 1.67 for the farthest, hard lattice, dev
    seeds 0/5/6, 104 start views with ties). The normalised reach keeps the learned direction's
    ranking and the paper's lambda_d, and lets a clear far view beat a half-blocked near one.

  Chosen on setup seed 0 of the hard lattice, reported on others. Share of the Current-View-to-
  Oracle utility gap closed on seed 0: raw visible shares without pi' 19.6 %, either the readable
  share (s_0 = 0.5) or pi' alone 22.3 %, both 31.8 % (s_0 = 0.3 / 0.6 / 0.7: 29.7 / 31.8 / 31.8 %).
  The normalised reach and the power were chosen on dev seeds 0, 5 and 6 (mean share of the gap,
  with the line-of-sight height bound of ``inspection.visibility``): paper reach 27.0 %
  (p = 1), normalised reach 31.1 / 34.3 / 32.7 % at p = 1 / 2 / 4; tempering the reach further
  (its square or fourth root) gave 34.4 %, dropping it 33.9 %.
* Ties in S_view go to the cheaper move, then to lattice order.
* No qualifying candidate: ``stay`` when no required role is missing (sum_q B_t = 0: the current
  view already holds what the claim needs), otherwise ``defer`` (hand over to a person).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from inspection.preferences import ViewPreferences
from kb import TaskKB
from protocols import AZIMUTH_UNIT_DEG, ELEVATION_UNIT_DEG, ORBIT_TOKENS, LatticeSpec

__all__ = [
    "CandidateViews",
    "SelectionConfig",
    "SelectionRequest",
    "ViewSelection",
    "ViewSelector",
    "kappa",
    "motion_cost",
]

Action = Literal["acquire", "stay", "defer"]

_TOKENS = tuple(ORBIT_TOKENS)
_TOKEN_DIRS = np.array([ORBIT_TOKENS[t] for t in _TOKENS], dtype=float)
_TOKEN_UNIT = _TOKEN_DIRS / np.linalg.norm(_TOKEN_DIRS, axis=1, keepdims=True)  # (8, 2)


class SelectionConfig(BaseModel):
    """Selector constants; defaults are the paper's (Sec. Experiments, Supervision and Selection)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    lambda_d: float = Field(default=0.05, ge=0.0)  # motion-cost weight (Eq. view_score)
    tau_view: float = Field(default=0.02)  # tau^V, both cutoffs of the acquisition rule
    role_threshold: float = Field(default=0.65, gt=0.0, le=1.0)  # M_t = clip(1 - e/0.65)
    kappa_power: float = Field(default=4.0, gt=0.0)  # kappa = max(0, cos)^4
    eps_decidability: float = Field(default=1e-6, gt=0.0, lt=1.0)  # epsilon_D (Eq. decidability)
    eps_reveal: float = Field(default=1e-9, gt=0.0)  # epsilon of L_hat (Eq. role_projection)
    visibility_ratio_clip: tuple[float, float] = (0.25, 4.0)  # F_kq clip (Eq. role_projection)
    clause_screening: bool = True  # off: acquire on S_view alone (ablation)
    quality: float = Field(default=1.0, ge=0.0, le=1.0)  # Q of a calibrated robot pose (Eq. record_kernel)
    snap_deg: float = Field(default=1.0, ge=0.0)  # a camera this close to a lattice view is at that view
    # extension (module docstring): with a line-of-sight prediction in the request, scale each
    # candidate's reveal G_{t,k}, L_kq by its readable share and (geometric_policy) condition pi on
    # it; off: the paper's F_kq in the preservation loss only
    line_of_sight: bool = True
    # the visible share below which a region reads nothing (module docstring: rho_k)
    readable_share: float = Field(default=0.5, ge=0.0, lt=1.0)
    # extension: condition pi on the line-of-sight prediction (module docstring: pi')
    geometric_policy: bool = True
    # extension, with a line-of-sight prediction: the reach in G_{t,k} relative to the role's
    # best-reached candidate, and the readable share to this power (module docstring)
    normalised_reach: bool = True
    sight_power: float = Field(default=2.0, gt=0.0)


@dataclass(frozen=True)
class CandidateViews:
    """K candidate views: ids and object-centred yaw / elevation in degrees (arrays of shape (K,))."""

    ids: tuple[str, ...]
    yaw_deg: np.ndarray
    elevation_deg: np.ndarray

    def __post_init__(self) -> None:
        yaw = np.asarray(self.yaw_deg, dtype=float)
        el = np.asarray(self.elevation_deg, dtype=float)
        if yaw.shape != (len(self.ids),) or el.shape != (len(self.ids),):
            raise ValueError("ids, yaw_deg and elevation_deg must have the same length")
        if not self.ids:
            raise ValueError("at least one candidate view is needed")
        object.__setattr__(self, "yaw_deg", yaw)
        object.__setattr__(self, "elevation_deg", el)

    @classmethod
    def from_lattice(cls, lattice: LatticeSpec) -> CandidateViews:
        return cls(
            ids=tuple(lattice.ids),
            yaw_deg=np.array([v.yaw_deg for v in lattice.views]),
            elevation_deg=np.array([v.elevation_deg for v in lattice.views]),
        )

    def __len__(self) -> int:
        return len(self.ids)

    def index(self, view_id: str) -> int:
        try:
            return self.ids.index(view_id)
        except ValueError:
            raise KeyError(f"no candidate view {view_id!r}") from None


@dataclass(frozen=True)
class SelectionRequest:
    """What the selector knows: the deficit and where the camera is now (never a candidate image)."""

    claim: str
    missing_roles: Mapping[str, float] = field(default_factory=dict)  # M_t(c, q)
    role_scores: Mapping[str, float] = field(default_factory=dict)  # e_tq
    family: str | None = None  # known counterfactual category f_t
    current_view: str | None = None  # a lattice view id, when the camera is at one
    current_yaw_deg: float | None = None  # else the current object-centred direction
    current_elevation_deg: float | None = None
    visibility_ratio: np.ndarray | None = None  # F_kq, shape (K, Q) in ``ViewSelector.roles`` order
    # predicted visible share of the claim's region from each candidate, (K,), and from the current
    # view (``inspection.visibility``); gives F_k = rho_k / rho_t when visibility_ratio is None
    view_visibility: np.ndarray | None = None
    current_visibility: float | None = None


@dataclass(frozen=True)
class ViewSelection:
    """The decision and every score behind it (arrays over all K candidates, NaN for the current view)."""

    action: Action
    view_index: int | None
    view_id: str | None
    scores: np.ndarray  # S_view (Eq. view_score)
    decidability: np.ndarray  # D(c, V_k) (Eq. decidability)
    current_decidability: float  # D(c, V_t)
    cost: np.ndarray  # d(V_t, V_k)
    reason: str

    def score_map(self, ids: Sequence[str]) -> dict[str, float]:
        return {i: float(s) for i, s in zip(ids, self.scores, strict=True) if math.isfinite(s)}

    def decidability_map(self, ids: Sequence[str]) -> dict[str, float]:
        return {
            i: float(min(1.0, max(0.0, x)))
            for i, x in zip(ids, self.decidability, strict=True)
            if math.isfinite(x)
        }


def _wrap_deg(x: np.ndarray) -> np.ndarray:
    return (x + 180.0) % 360.0 - 180.0


def motion_cost(d_yaw_deg: np.ndarray, d_elevation_deg: np.ndarray) -> np.ndarray:
    """d = |dpsi|/45 deg + |dtheta|/30 deg (Eq. view_score)."""
    return np.abs(d_yaw_deg) / AZIMUTH_UNIT_DEG + np.abs(d_elevation_deg) / ELEVATION_UNIT_DEG


def kappa(d_yaw_deg: np.ndarray, d_elevation_deg: np.ndarray, power: float = 4.0) -> np.ndarray:
    """kappa(dv, Delta) = max(0, cos)^power per orbit token on (dpsi/45, dtheta/30); shape (K, 8)."""
    u = np.stack(
        [np.asarray(d_yaw_deg) / AZIMUTH_UNIT_DEG, np.asarray(d_elevation_deg) / ELEVATION_UNIT_DEG], -1
    )
    norm = np.linalg.norm(u, axis=-1, keepdims=True)
    cos = (u @ _TOKEN_UNIT.T) / np.where(norm > 0, norm, 1.0)
    cos = np.where(norm > 0, cos, 0.0)  # no motion reveals nothing
    return np.maximum(cos, 0.0) ** power


@dataclass(frozen=True)
class _ClaimPlan:
    """Per-claim arrays that do not depend on the deficit (cached by the selector)."""

    roles: tuple[str, ...]
    requirement: np.ndarray  # R(c, q), (Q,)
    policy: np.ndarray  # pi(dv | c, q), (Q, 8)
    sqrt_zeta: np.ndarray  # sqrt of action concentration, (Q,)
    clause_roles: np.ndarray  # a_jq, (J, Q), rows sum to 1
    clause_weights: np.ndarray  # bbar_j, (J,)
    families: dict[str, float]  # omega_f
    chi: dict[str, np.ndarray]  # chi(f, q) per KB family, (Q,)
    compat: np.ndarray  # J_t(c, q) = sum_f omega_f chi(f, q), (Q,)


def _concentration(policy: np.ndarray) -> np.ndarray:
    """zeta = 1 - H(pi) / log |Delta V| per row of ``policy`` (Eq. role_projection), in [0, 1]."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ent = -np.where(policy > 0, policy * np.log(policy), 0.0).sum(axis=1)
    return np.clip(1.0 - ent / math.log(policy.shape[1]), 0.0, 1.0)


def _conditioned_policy(
    policy: np.ndarray, kap: np.ndarray, readable: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(pi', sqrt(zeta')): pi(dv|c,q) times the kappa-weighted readable share of the views in
    direction dv, renormalised per role (module docstring). ``kap`` is (K, 8), ``readable`` (K,); a
    direction with no candidate keeps weight 1, a role whose every direction is ruled out keeps pi."""
    w = kap.sum(axis=0)
    direction = np.where(w > 0, (kap * readable[:, None]).sum(axis=0) / np.where(w > 0, w, 1.0), 1.0)
    post = policy * direction
    total = post.sum(axis=1, keepdims=True)
    conditioned = np.where(total > 0, post / np.where(total > 0, total, 1.0), policy)
    return conditioned, np.sqrt(_concentration(conditioned))


class ViewSelector:
    """Scores a lattice for a deficit with one set of preferences; caches per-claim arrays."""

    def __init__(
        self,
        kb: TaskKB,
        preferences: ViewPreferences,
        candidates: CandidateViews | LatticeSpec,
        config: SelectionConfig = SelectionConfig(),
    ) -> None:
        self.kb = kb
        self.preferences = preferences
        self.candidates = (
            CandidateViews.from_lattice(candidates) if isinstance(candidates, LatticeSpec) else candidates
        )
        self.config = config
        self._plans: dict[str, _ClaimPlan] = {}

    # -- per-claim constants ---------------------------------------------------------------------
    def plan(self, claim_id: str) -> _ClaimPlan:
        plan = self._plans.get(claim_id)
        if plan is None:
            plan = self._plans[claim_id] = self._make_plan(claim_id)
        return plan

    def roles(self, claim_id: str) -> tuple[str, ...]:
        return self.plan(claim_id).roles

    def _make_plan(self, claim_id: str) -> _ClaimPlan:
        claim = self.kb.claim(claim_id)
        roles = list(claim.roles())
        roles += [q for q in claim.requirement_prior if q not in roles]
        q_index = {q: i for i, q in enumerate(roles)}
        prefs = self.preferences
        requirement = np.array([prefs.requirement(claim_id, q) for q in roles], dtype=float)
        policy = np.zeros((len(roles), len(_TOKENS)))
        for i, q in enumerate(roles):
            pi = prefs.action_policy(claim_id, q)
            policy[i] = [float(pi.get(t, 0.0)) for t in _TOKENS]
            total = policy[i].sum()
            policy[i] = policy[i] / total if total > 0 else 1.0 / len(_TOKENS)
        zeta = _concentration(policy)  # action concentration
        clause_roles = np.zeros((len(claim.clauses), len(roles)))
        for j, clause in enumerate(claim.clauses):
            for q, a in clause.roles.items():
                clause_roles[j, q_index[q]] = a
            clause_roles[j] /= clause_roles[j].sum()
        weights = np.array([c.weight for c in claim.clauses], dtype=float)
        counts: dict[str, float] = {}
        for cf in claim.counterfactuals:
            counts[cf.family] = counts.get(cf.family, 0.0) + 1.0
        total = sum(counts.values())
        families = {f: n / total for f, n in counts.items()}
        chi = {
            f: np.array([float(table.get(q, 0.0)) for q in roles])
            for f, table in self.kb.counterfactual_families.items()
        }
        if families:
            compat = sum(
                (w * chi.get(f, np.zeros(len(roles))) for f, w in families.items()), np.zeros(len(roles))
            )
        else:
            compat = np.ones(len(roles))
        return _ClaimPlan(
            roles=tuple(roles),
            requirement=requirement,
            policy=policy,
            sqrt_zeta=np.sqrt(zeta),
            clause_roles=clause_roles,
            clause_weights=weights / weights.sum(),
            families=families,
            chi=chi,
            compat=np.asarray(compat, dtype=float),
        )

    # -- the deficit's evidence ------------------------------------------------------------------
    def _evidence(self, plan: _ClaimPlan, req: SelectionRequest) -> tuple[np.ndarray, np.ndarray]:
        """(v_{t,q}, M_t(c,q)) over the plan's roles."""
        thr = self.config.role_threshold
        v = np.empty(len(plan.roles))
        m = np.empty(len(plan.roles))
        for i, q in enumerate(plan.roles):
            if q in req.role_scores:
                v[i] = min(1.0, max(0.0, float(req.role_scores[q]) / thr))
            elif q in req.missing_roles:
                v[i] = 1.0 - min(1.0, max(0.0, float(req.missing_roles[q])))
            else:
                v[i] = 0.0
            m[i] = min(1.0, max(0.0, float(req.missing_roles[q]))) if q in req.missing_roles else 1.0 - v[i]
        return v, m

    def _readable(self, visibility: np.ndarray | Sequence[float] | None, k: int) -> np.ndarray:
        """rho = clip((s - s_0) / (1 - s_0), 0, 1) of visible shares s, shape (k,) (module docstring)."""
        s0 = self.config.readable_share
        share = np.clip(np.asarray(visibility, dtype=float).reshape(k), 0.0, 1.0)
        return np.clip((share - s0) / (1.0 - s0), 0.0, 1.0)

    def _decidability(self, plan: _ClaimPlan, nu: np.ndarray) -> np.ndarray:
        """D(c, V) for predicted evidence nu of shape (Q, K) (Eq. decidability)."""
        eps = self.config.eps_decidability
        log_miss = np.log(np.maximum(eps, 1.0 - nu))  # (Q, K)
        sigma = 1.0 - np.exp(plan.clause_roles @ log_miss)  # (J, K)
        return np.exp(plan.clause_weights @ np.log(np.maximum(eps, sigma)))  # (K,)

    # -- selection -------------------------------------------------------------------------------
    def displacement(self, req: SelectionRequest) -> tuple[np.ndarray, np.ndarray, int | None]:
        cand = self.candidates
        current: int | None = None
        if req.current_view is not None:
            current = cand.index(req.current_view)
            yaw0, el0 = cand.yaw_deg[current], cand.elevation_deg[current]
        elif req.current_yaw_deg is not None and req.current_elevation_deg is not None:
            yaw0, el0 = float(req.current_yaw_deg), float(req.current_elevation_deg)
            off = np.hypot(_wrap_deg(cand.yaw_deg - yaw0), cand.elevation_deg - el0)
            near = int(np.argmin(off))
            if off[near] <= self.config.snap_deg:  # the camera is at a lattice view
                current = near
        else:
            raise ValueError("the request needs current_view or the current yaw and elevation")
        return _wrap_deg(cand.yaw_deg - yaw0), cand.elevation_deg - el0, current

    def select(self, req: SelectionRequest) -> ViewSelection:
        cfg = self.config
        plan = self.plan(req.claim)
        d_yaw, d_el, current = self.displacement(req)
        k = len(self.candidates)
        v, m = self._evidence(plan, req)

        # H_t and its normalisation (Eq. view_score): known category f_t gives chi(f_t, q) J_t
        compat = plan.compat
        h = compat * plan.chi[req.family] if req.family in plan.chi and plan.families else compat.copy()
        missing = m > 0
        r_miss = plan.requirement[missing]
        z = float((r_miss * h[missing]).sum() / r_miss.sum()) if r_miss.sum() > 0 else 0.0
        h_bar = h / (z if z > 0 else 1.0)
        b = plan.requirement * m * h_bar  # B_t(c, q)

        cost = motion_cost(d_yaw, d_el)  # d(V_t, V_k)
        kap = kappa(d_yaw, d_el, cfg.kappa_power)  # kappa(dv, Delta_tk), (K, 8)
        rho = None if req.view_visibility is None else self._readable(req.view_visibility, k)  # rho_k
        extend = cfg.line_of_sight and rho is not None
        sight = rho**cfg.sight_power if extend else np.ones(k)  # scales the reveal (extension)
        policy, sqrt_zeta = plan.policy, plan.sqrt_zeta
        if extend and cfg.geometric_policy:
            policy, sqrt_zeta = _conditioned_policy(plan.policy, kap, sight)  # pi', sqrt(zeta')
        reach = policy @ kap.T  # sum_dv pi kappa, (Q, K)
        reach_g = reach  # the reach in G_{t,k}
        if extend and cfg.normalised_reach:  # relative to the role's best-reached candidate
            reach_g = reach / np.maximum(cfg.eps_reveal, reach.max(axis=1, keepdims=True))
        reveal = np.ones((len(plan.roles), k))  # A_{t,k}(q) (Eq. geometry_correction)
        dpsi, dtheta = np.radians(d_yaw), np.radians(d_el)
        for i, q in enumerate(plan.roles):
            if b[i] > 0 or (1.0 - v[i]) > 0:
                a, _ = self.preferences.reveal_correction(
                    req.claim, q, plan.families, dpsi, dtheta, cfg.quality
                )
                reveal[i] = a
        gain = reveal * reach_g * sight  # G_{t,k}(q), x line-of-sight visibility (extension)
        scores = b @ gain - cfg.lambda_d * cost  # S_view (Eq. view_score)

        # predicted evidence and clause screening (Eqs. role_projection, decidability)
        lift = np.sqrt(reveal) * reach  # L_kq
        if current is not None:
            lift[:, current] = 0.0
        # L_hat, x line-of-sight visibility (extension; after the normalisation, so that a blocked
        # view's predicted reveal drops even when it is the only one in the preferred direction)
        lift_hat = lift / np.maximum(cfg.eps_reveal, lift.max(axis=1, keepdims=True)) * sight
        d_nu = ((1.0 - v) * sqrt_zeta * plan.compat)[:, None] * lift_hat
        if req.visibility_ratio is not None:
            ratio = np.clip(np.asarray(req.visibility_ratio, dtype=float).T, *cfg.visibility_ratio_clip)
        elif rho is not None and req.current_visibility is not None:
            now = float(self._readable(np.array([req.current_visibility]), 1)[0])
            f_k = rho / max(now, 1e-6)  # F_kq = rho_k / rho_t
            ratio = np.broadcast_to(np.clip(f_k, *cfg.visibility_ratio_clip), (len(plan.roles), k))
        else:
            ratio = np.ones((len(plan.roles), k))  # unavailable geometry: F_kq = 1
        loss = v[:, None] * np.maximum(0.0, 1.0 - ratio)  # preservation loss l_kq
        if extend:
            loss = loss - v[:, None] * np.maximum(0.0, ratio - 1.0)  # extension: seen evidence x F_kq
        nu = np.clip(v[:, None] + d_nu - loss, 0.0, 1.0)
        decid = self._decidability(plan, nu)
        d_now = float(self._decidability(plan, v[:, None])[0])

        ok = scores >= cfg.tau_view
        if cfg.clause_screening:
            ok &= (decid - d_now - cfg.lambda_d * cost) > cfg.tau_view
        if current is not None:
            ok[current] = False
            scores[current] = np.nan
            decid[current] = np.nan
        if ok.any():
            idx = np.flatnonzero(ok)
            best = idx[np.lexsort((idx, cost[idx], -scores[idx]))[0]]
            return ViewSelection(
                "acquire", int(best), self.candidates.ids[best], scores, decid, d_now, cost,
                f"S_view {scores[best]:.3f}, D {d_now:.3f} -> {decid[best]:.3f}",
            )  # fmt: skip
        if b.sum() <= 0:
            return ViewSelection(
                "stay", current, None, scores, decid, d_now, cost, "no required role is missing"
            )
        return ViewSelection(
            "defer",
            current,
            None,
            scores,
            decid,
            d_now,
            cost,
            "no candidate passes tau^V on S_view and D gain",
        )
