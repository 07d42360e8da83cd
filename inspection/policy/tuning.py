"""Leave-one-session-out calibration of the learning settings (paper: Experiments, supervision).

* Requirement settings (beta of Eq. requirement) are chosen by **episode-balanced role negative
  log-likelihood**: for each held-out session, R is fitted on the other sessions; each held-out record
  with w^R > 0 scores -log(R(c,q) / sum_q' R(c,q')), records of one transition (episode) are averaged
  first, then episodes are averaged, then sessions' episodes pooled.
* Geometric settings (kernel kind and prior strength lambda_K) are chosen by **helpful-outcome Brier
  loss**: for each held-out geometric record, (p_g - 1[y^g > 0])^2 with p_g from a memory of the
  other sessions (Eq. geometry_prediction), weighted equally.

With fewer than two sessions, or no held-out records, the defaults stay (the paper's constants) and
the loss is reported as NaN. Ties keep the earlier candidate, so the result is deterministic.

Cost (why the loops look like this): Eq. requirement depends on the records only through per
(claim, role) weight sums, so each held-out fit starts from the all-session sums minus the held-out
session's - O(sessions x claim-role pairs), not O(sessions x records). The Brier loss asks one
memory for every held-out record at once (``GeometricMemory.leave_one_session_out``), which is
quadratic in the geometric records; above ``BRIER_MAX_HELD_OUT`` (4,000) held-out records, every
k-th record in session order is scored (choice: the loss is a mean, and 4,000 samples fix it to
about +-0.01; below the cap every record is scored, exactly as the exhaustive loop).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from kb import TaskKB
from protocols import KernelSettingsModel, PolicyRecord

from .kernel import GeometricMemory
from .requirements import RequirementRecord, fit_requirements

__all__ = ["BETA_GRID", "BRIER_MAX_HELD_OUT", "KERNEL_GRID", "choose_beta", "choose_kernel"]

BRIER_MAX_HELD_OUT = 4000

BETA_GRID = (0.1, 0.25, 0.5, 1.0, 2.0)
KERNEL_GRID = (
    KernelSettingsModel(kind="parallax", prior_strength=1.0),
    KernelSettingsModel(kind="parallax", prior_strength=0.5),
    KernelSettingsModel(kind="parallax", prior_strength=2.0),
    KernelSettingsModel(kind="parallax", prior_strength=4.0),
    KernelSettingsModel(kind="directional", prior_strength=1e6),  # the paper's "identity" kernel
)


def _sessions(records: Sequence[PolicyRecord]) -> list[str]:
    return sorted({r.session for r in records})


def requirement_nll(kb: TaskKB, records: Sequence[PolicyRecord], beta: float) -> float:
    by_session: dict[str, list[PolicyRecord]] = {}
    sums: dict[str, dict[tuple[str, str], float]] = {}
    total: dict[tuple[str, str], float] = {}
    for r in records:
        by_session.setdefault(r.session, []).append(r)
        if r.w_r > 0:
            key = (r.claim, r.role)
            held = sums.setdefault(r.session, {})
            held[key] = held.get(key, 0.0) + r.w_r
            total[key] = total.get(key, 0.0) + r.w_r
    losses: list[float] = []
    for held in sorted(by_session):
        minus = sums.get(held, {})
        train = []
        for (claim, role), w in total.items():
            rest = w - minus.get((claim, role), 0.0)
            if rest > 1e-12 * max(1.0, w):  # the other sessions' weight (0 up to rounding: none)
                train.append(RequirementRecord(claim, role, rest))
        req = fit_requirements(kb, train, beta)
        by_episode: dict[str, list[float]] = {}
        for r in by_session[held]:
            if r.w_r <= 0:
                continue
            table = req.get(r.claim, {})
            norm = sum(table.values())
            p = table.get(r.role, 0.0) / norm if norm > 0 else 0.0
            by_episode.setdefault(r.episode, []).append(-math.log(max(p, 1e-6)))
        losses.extend(float(np.mean(v)) for v in by_episode.values())
    return float(np.mean(losses)) if losses else math.nan


def choose_beta(kb: TaskKB, records: Sequence[PolicyRecord], default: float = 0.25) -> tuple[float, float]:
    """(beta, its LOSO NLL); the default with NaN when it cannot be calibrated."""
    if len(_sessions(records)) < 2:
        return default, math.nan
    scored = [(requirement_nll(kb, records, b), b) for b in BETA_GRID]
    scored = [(loss, b) for loss, b in scored if not math.isnan(loss)]
    if not scored:
        return default, math.nan
    best = min(scored, key=lambda x: x[0])
    return best[1], best[0]


def helpful_brier(
    records: Sequence[PolicyRecord], kernel: KernelSettingsModel, max_held_out: int = BRIER_MAX_HELD_OUT
) -> float:
    memory = GeometricMemory(records, kernel)
    rows = sorted(range(memory.size), key=lambda i: memory.rows[i].session)
    if len(rows) > max_held_out:  # every k-th held-out record (module docstring)
        rows = [rows[round(j)] for j in np.linspace(0, len(rows) - 1, max_held_out)]
    groups: dict[tuple[str, str, str], list[int]] = {}
    for i in rows:
        r = memory.rows[i]
        groups.setdefault((r.claim, r.role, r.family), []).append(i)
    losses: list[float] = []
    for (claim, role, family), idx in groups.items():
        p_g = memory.leave_one_session_out(claim, role, family, np.array(idx))
        y = np.array([1.0 if memory.rows[i].signed_gain > 0 else 0.0 for i in idx])
        losses.extend(((p_g - y) ** 2).tolist())
    return float(np.mean(losses)) if losses else math.nan


def choose_kernel(records: Sequence[PolicyRecord]) -> tuple[KernelSettingsModel, float]:
    """(kernel settings, their LOSO Brier loss); the first grid entry with NaN when not calibratable."""
    if len(_sessions(records)) < 2:
        return KERNEL_GRID[0], math.nan
    scored = [(helpful_brier(records, k), i) for i, k in enumerate(KERNEL_GRID)]
    scored = [(loss, i) for loss, i in scored if not math.isnan(loss)]
    if not scored:
        return KERNEL_GRID[0], math.nan
    loss, i = min(scored, key=lambda x: (x[0], x[1]))
    return KERNEL_GRID[i], loss
