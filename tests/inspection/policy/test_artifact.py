from collections.abc import Mapping
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np
import pytest

from inspection.policy import LearnedPolicy, PolicyLoadError, load_policy
from protocols import ORBIT_TOKENS, PolicyArtifact, PolicyProvenance, PolicyRecord
from tests.inspection.policy.test_kernel import _rec


@runtime_checkable
class _ViewPreferences(Protocol):  # the selection side's structural protocol (interface contract)
    def requirement(self, claim: str, role: str) -> float: ...
    def action_policy(self, claim: str, role: str) -> Mapping[str, float]: ...
    def reveal_correction(self, claim, role, family_weights, d_azimuth_rad, d_elevation_rad, quality=1.0): ...


def _artifact(records: list[PolicyRecord]) -> PolicyArtifact:
    return PolicyArtifact(
        task="gearbox",
        requirements={"c": {"q": 0.7}},
        requirement_prior={"c": {"q": 1.0, "r": 0.5}},
        records=records,
        provenance=PolicyProvenance(created_ns=1, task="gearbox", kb_digest="abc"),
    )


def test_learned_policy_implements_view_preferences() -> None:
    policy = LearnedPolicy(_artifact([]))
    assert isinstance(policy, _ViewPreferences)
    try:
        from inspection.preferences import ViewPreferences
    except ImportError:
        return
    assert isinstance(policy, ViewPreferences)


def test_requirement_backs_off_to_the_prior() -> None:
    policy = LearnedPolicy(_artifact([]))
    assert policy.requirement("c", "q") == 0.7
    assert policy.requirement("c", "r") == 0.5
    assert policy.requirement("unknown", "q") == 0.0
    assert policy.with_ablation(requirement_weighting=False).requirement("c", "q") == 1.0


def test_action_policy_sums_to_one_over_the_tokens() -> None:
    policy = LearnedPolicy(_artifact([_rec(i, 0.8, 0.5) for i in range(5)]))
    pi = policy.action_policy("c", "q")
    assert set(pi) == set(ORBIT_TOKENS) and sum(pi.values()) == pytest.approx(1.0)
    assert pi["right"] == pi["left"] > pi["up"]


def test_ablations() -> None:
    rejected = [_rec(i, 0.8, 0.5).model_copy(update={"w_pi": 0.0, "transfer": 0.0, "geo_weight": 0.0,
                                                      "outcome": "rejected", "reason": "object_relative"})
                for i in range(10)]  # fmt: skip
    policy = LearnedPolicy(_artifact(rejected))
    assert policy.action_policy("c", "q")["right"] == pytest.approx(1 / 8)
    unfiltered = policy.with_ablation(transfer_filter=False)
    assert unfiltered.action_policy("c", "q")["right"] > 1 / 8
    a, n = unfiltered.reveal_correction("c", "q", {"f": 1.0}, np.array([0.8]), np.array([0.0]))
    assert n[0] > 0
    a, n = unfiltered.with_ablation(calibration=False).reveal_correction("c", "q", {"f": 1.0}, np.array([0.8, 0.1]),
                                                                          np.array([0.0, 0.0]))  # fmt: skip
    assert a.tolist() == [1.0, 1.0] and n.tolist() == [0.0, 0.0]

    class Switches:
        transfer_filtering = False
        object_centred_calibration = False
        requirement_weighting = True
        conditional_counts = False

    ab = policy.ablated(Switches())
    assert not ab.switches.transfer_filter and not ab.switches.calibration and not ab.switches.claim_counts


def test_round_trip_and_bad_files(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    path.write_text(_artifact([_rec(0, 0.3, 0.2)]).model_dump_json())
    assert load_policy(path).artifact.records[0].d_azimuth_rad == 0.3
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(PolicyLoadError, match=r"bad\.json: not JSON"):
        load_policy(tmp_path / "bad.json")
    (tmp_path / "other.json").write_text('{"a": 1}')
    with pytest.raises(PolicyLoadError, match="not a policy artifact"):
        load_policy(tmp_path / "other.json")
    with pytest.raises(PolicyLoadError, match="cannot read"):
        load_policy(tmp_path / "missing.json")


def test_loading_does_not_need_torch_or_the_learning_stack() -> None:
    import subprocess
    import sys

    code = ("import sys; import inspection.policy as p; "
            "bad = [m for m in ('torch', 'cv2', 'dask', 'ultralytics') if m in sys.modules]; print(bad)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_shipped_policy_loads_through_the_selection_side_loader() -> None:
    from inspection.policy_loader import PolicyLoadError as LoaderError
    from inspection.policy_loader import load_preferences, shipped_policy_path
    from inspection.preferences import ViewPreferences
    from kb import load_kb, shipped_task

    kb = load_kb(shipped_task("gearbox"))
    prefs, source = load_preferences(kb)
    assert source == "shipped gearbox policy" and isinstance(prefs, ViewPreferences)
    assert isinstance(prefs, LearnedPolicy) and prefs.artifact.provenance.traces
    other = load_kb(shipped_task("bearing_block"))
    with pytest.raises(LoaderError, match="not 'bearing_block'"):
        load_preferences(other, shipped_policy_path("gearbox"))
