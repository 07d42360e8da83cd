"""One-step lattice replay: the hidden-candidate rule and the scoring of each policy."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pytest
from pydantic import BaseModel

from inspection.evaluate import Analysis, HiddenViews, LatticeSetup, ViewObservation, evaluate_lattice
from inspection.evaluate_report import gap_closed, write_report
from inspection.preferences import PriorPreferences
from kb import TaskKB, load_kb, shipped_task
from protocols import CameraGeometry, ClaimDeficit, LatticeSpec

CLAIM = "small_gear_inserted"
LAT = LatticeSpec.grid()


class TowardsRight(PriorPreferences):
    def action_policy(self, claim: str, role: str) -> Mapping[str, float]:
        return {"right": 1.0}


def _image(k: int) -> bytes:
    return b"\xff\xd8\xff" + bytes([k])


class FakeLivePath:
    """Stands in for perception + verifier: insufficient at every start view, 'supported' elsewhere."""

    def __init__(self) -> None:
        self.seen: list[int] = []

    def __call__(self, image: bytes, camera: CameraGeometry, claim: str) -> Analysis:
        k = image[-1]
        self.seen.append(k)
        deficit = ClaimDeficit(
            task="gearbox", session="replay", claim=claim, created_ns=1,
            role_scores={"identity_disambiguation": 0.1, "insertion": 0.1, "slot_relation": 0.1, "containment": 0.1},
        )  # fmt: skip
        return Analysis(state="insufficient", deficit=deficit)


@pytest.fixture(scope="module")
def kb() -> TaskKB:
    return load_kb(shipped_task("gearbox"))


def _setup(grades: list[int], name: str = "s0") -> LatticeSetup:
    views = [ViewObservation(_image(k), CameraGeometry()) for k in range(6)]
    return LatticeSetup(id=name, claim=CLAIM, outcome="supported", views=HiddenViews(views, grades))


def test_scores_of_each_policy(kb: TaskKB) -> None:
    grades = [0, 2, 1, 2, 0, 1]
    report = evaluate_lattice(kb, LAT, [_setup(grades)], FakeLivePath(), TowardsRight(kb))
    g = np.array(grades)
    p = report.policies
    assert report.n_trials == 6 and report.triggered == 6
    assert p["current_view"]["utility"] == pytest.approx(g.mean())
    assert p["current_view"]["verifiable_at_1"] == pytest.approx(2 / 6)
    # uniform non-current: per start view the mean of the other five grades
    assert p["uniform_noncurrent"]["utility"] == pytest.approx(
        np.mean([(g.sum() - g[k]) / 5 for k in range(6)])
    )
    assert p["oracle"] == {"utility": 2.0, "verifiable_at_1": 1.0}
    # no line-of-sight prediction here: the geometry alone knows nothing and averages the others
    assert report.components["line_of_sight_only"] == pytest.approx(p["uniform_noncurrent"])
    assert "no_normalised_reach" in report.components
    # 'right' from V0 -> V1 (2), V1 -> V2 (1), V3 -> V4 (0), V4 -> V5 (1); V2 and V5 have nothing to the right
    assert p["inspect"]["utility"] == pytest.approx((2 + 1 + 1 + 0 + 1 + 1) / 6)
    assert report.reverification["moved"] == 4 and report.reverification["correct_commitment"] == 0
    assert report.reverification["continued_abstention"] == 4  # the fake path never commits
    assert gap_closed(p) == pytest.approx((p["inspect"]["utility"] - g.mean()) / (2 - g.mean()))


def test_hidden_candidate_rule(kb: TaskKB) -> None:
    """Grades and candidate images reach only the scorer, after the choice."""
    setups = [_setup([0, 2, 1, 2, 0, 1], "a"), _setup([2, 0, 0, 1, 2, 1], "b")]
    live = FakeLivePath()
    report = evaluate_lattice(kb, LAT, setups, live, TowardsRight(kb))
    for s in setups:
        log = s.views.log
        for start in range(6):
            trial = log[: log.index(("score", "grades", -1)) + 1]
            assert trial[0] == ("select", "image", start)  # the policy stage saw the start view only
            assert all(stage == "score" for stage, _, _ in trial[1:])
            log = log[len(trial) :]
            while log and log[0][0] == "score":  # the acquired image, after the grades were read
                log = log[1:]
    # the choices do not depend on the hidden grades: permuting them leaves every choice unchanged
    permuted = [_setup([1, 0, 2, 0, 2, 2], "a"), _setup([0, 1, 2, 2, 0, 0], "b")]
    again = evaluate_lattice(kb, LAT, permuted, FakeLivePath(), TowardsRight(kb))
    assert [t.get("inspect_view") for t in report.trials] == [t.get("inspect_view") for t in again.trials]


def test_untriggered_trials_stay_and_report_files(kb: TaskKB, tmp_path) -> None:
    def committed(image: bytes, camera: CameraGeometry, claim: str) -> Analysis:
        return Analysis(state="supported", deficit=None)

    report = evaluate_lattice(kb, LAT, [_setup([0, 2, 1, 2, 0, 1])], committed, TowardsRight(kb))
    assert report.triggered == 0
    for name in ("uniform_noncurrent", "minimum_cost", "claim_prior", "inspect"):
        assert report.policies[name] == report.policies["current_view"]
    write_report(report, tmp_path, "test", "data: unit test", {"seed": 0})
    for f in (
        "inspection.json",
        "components.json",
        "paired.json",
        "reverification.json",
        "budget_sweep.png",
        "tables.md",
    ):
        assert (tmp_path / f).stat().st_size > 0
    assert "paper Utility" in (tmp_path / "tables.md").read_text()


class _Record(BaseModel):
    action_family: str | None = None


class _Artifact(BaseModel):
    records: list[_Record]


class RecordPolicy(PriorPreferences):
    """'right' once it holds a horizontal motion record, uniform (so it defers) without one."""

    def __init__(self, artifact: _Artifact, switches: object = None) -> None:
        super().__init__(load_kb(shipped_task("gearbox")))
        self.artifact = artifact

    def action_policy(self, claim: str, role: str) -> Mapping[str, float]:
        if any(r.action_family == "horizontal" for r in self.artifact.records):
            return {"right": 1.0}
        return super().action_policy(claim, role)


def test_record_budget_sweep(kb: TaskKB) -> None:
    records = (
        [_Record(action_family="horizontal")]
        + [_Record(action_family=None)] * 3
        + [_Record(action_family="up")] * 3
    )
    report = evaluate_lattice(
        kb, LAT, [_setup([0, 2, 1, 2, 0, 1])], FakeLivePath(), RecordPolicy(_Artifact(records=records))
    )
    budgets = sorted({int(p["records"]) for p in report.budget_sweep})
    assert budgets == [0, 1, 2, 3, 4]  # 4 motion-role records: 0, 25, 50, 75, 100 %
    per = {b: [p for p in report.budget_sweep if p["records"] == b] for b in budgets}
    assert len(per[0]) == len(per[4]) == 1 and all(len(per[b]) == 5 for b in (1, 2, 3))
    current = report.policies["current_view"]["utility"]
    assert per[0][0]["utility"] == pytest.approx(current)  # no records: it defers, as the prior does
    assert per[4][0]["utility"] == pytest.approx(report.policies["inspect"]["utility"])
