"""Leave-one-session-out calibration: the fast paths equal the exhaustive definitions."""

import math

import numpy as np
import pytest

from inspection.policy.kernel import GeometricMemory
from inspection.policy.requirements import RequirementRecord, fit_requirements
from inspection.policy.tuning import KERNEL_GRID, choose_beta, choose_kernel, helpful_brier, requirement_nll
from kb import load_kb, shipped_task
from protocols import KernelSettingsModel, PolicyRecord


def _records(n: int, sessions: int, seed: int = 0) -> list[PolicyRecord]:
    kb = load_kb(shipped_task("gearbox"))
    claims = [c for c in kb.step_claims()]
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        claim = claims[int(rng.integers(len(claims)))]
        roles = kb.claim(claim).roles()
        geo = rng.random() < 0.8
        out.append(PolicyRecord(
            session=f"s{int(rng.integers(sessions))}", episode=f"e{i // 2}", claim=claim,
            role=roles[int(rng.integers(len(roles)))], family=("generic", "identity")[int(rng.integers(2))],
            outcome="view_transferable", reason="camera_motion", transfer=0.8, transfer_as_camera=0.8,
            rho=0.9, importance=0.5, gain=0.3, w_pi=0.1, w_pi_as_camera=0.1,
            w_r=float(rng.random()) if rng.random() < 0.9 else 0.0,
            d_azimuth_rad=float(rng.normal(0, 0.8)) if geo else None,
            d_elevation_rad=float(rng.normal(0, 0.5)) if geo else None,
            quality=float(rng.random()), signed_gain=float(rng.normal(0.05, 0.2)),
            geo_weight=float(rng.random()) if geo else 0.0,
        ))  # fmt: skip
    return out


def _sessions(records: list[PolicyRecord]) -> list[str]:
    return sorted({r.session for r in records})


def _nll_exhaustive(kb, records, beta) -> float:  # the definition: refit on the other sessions' records
    losses = []
    for held in _sessions(records):
        req = fit_requirements(
            kb, [RequirementRecord(r.claim, r.role, r.w_r) for r in records if r.session != held], beta
        )
        by_episode: dict[str, list[float]] = {}
        for r in records:
            if r.session == held and r.w_r > 0:
                table = req.get(r.claim, {})
                total = sum(table.values())
                p = table.get(r.role, 0.0) / total if total > 0 else 0.0
                by_episode.setdefault(r.episode, []).append(-math.log(max(p, 1e-6)))
        losses.extend(float(np.mean(v)) for v in by_episode.values())
    return float(np.mean(losses))


def _brier_exhaustive(records, kernel) -> float:  # the definition: one memory per held-out session
    geo = [r for r in records if r.d_azimuth_rad is not None and r.geo_weight > 0]
    losses = []
    for held in _sessions(geo):
        memory = GeometricMemory([r for r in geo if r.session != held], kernel)
        for r in geo:
            if r.session == held:
                p, *_ = memory.predict(r.claim, r.role, r.family, np.array([r.d_azimuth_rad]),
                                       np.array([r.d_elevation_rad]), r.quality)  # fmt: skip
                losses.append((p[0] - (1.0 if r.signed_gain > 0 else 0.0)) ** 2)
    return float(np.mean(losses))


@pytest.mark.parametrize("beta", [0.1, 2.0])
def test_requirement_nll_equals_refitting_per_held_out_session(beta: float) -> None:
    kb = load_kb(shipped_task("gearbox"))
    records = _records(300, 7)
    assert requirement_nll(kb, records, beta) == pytest.approx(_nll_exhaustive(kb, records, beta), rel=1e-9)


@pytest.mark.parametrize("kernel", list(KERNEL_GRID))
def test_helpful_brier_equals_one_memory_per_held_out_session(kernel: KernelSettingsModel) -> None:
    records = _records(300, 7, seed=1)
    assert helpful_brier(records, kernel) == pytest.approx(_brier_exhaustive(records, kernel), rel=1e-9)


def test_single_geometric_session_scores_the_context_prior() -> None:
    records = [r.model_copy(update={"session": "only"}) for r in _records(40, 1, seed=2)]
    # no other session to learn from: p_g = 0.5 for every held-out record, as a memory without records
    assert helpful_brier(records, KERNEL_GRID[0]) == pytest.approx(_brier_exhaustive(records, KERNEL_GRID[0]))


def test_brier_cap_scores_a_spread_subsample() -> None:
    records = _records(400, 9, seed=3)
    full = helpful_brier(records, KERNEL_GRID[0])
    capped = helpful_brier(records, KERNEL_GRID[0], max_held_out=100)
    assert capped != full and abs(capped - full) < 0.05


def test_choices_are_deterministic_and_fall_back_with_one_session() -> None:
    kb = load_kb(shipped_task("gearbox"))
    records = _records(200, 5, seed=4)
    beta, loss = choose_beta(kb, records)
    assert choose_beta(kb, list(reversed(records))) == (beta, pytest.approx(loss, rel=1e-12))
    assert choose_kernel(records)[0] == choose_kernel(list(reversed(records)))[0]
    one = [r.model_copy(update={"session": "only"}) for r in records]
    assert choose_beta(kb, one)[0] == 0.25 and math.isnan(choose_beta(kb, one)[1])
    assert choose_kernel(one)[0] == KERNEL_GRID[0] and math.isnan(choose_kernel(one)[1])
