"""KB loading and validation: the shipped gearbox loads; each kind of error is reported with its path."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from kb import KBValidationError, load_kb, parse_kb, shipped_task

GEARBOX = shipped_task("gearbox")


@pytest.fixture()
def raw() -> dict:
    return yaml.safe_load(GEARBOX.read_text())


def errors_of(data: dict) -> list[str]:
    with pytest.raises(KBValidationError) as info:
        parse_kb(data, "task.yaml")
    return [str(e) for e in info.value.errors]


def test_gearbox_loads_with_the_papers_setting() -> None:
    kb = load_kb(GEARBOX)
    assert kb.task == "gearbox"
    assert len(kb.parts) == 8
    assert [s.id for s in kb.steps] == kb.step_order() == ["S1", "S2", "S3", "S4"]
    assert len(kb.roles) == 8
    pairs = {frozenset((p.id, o)) for p in kb.parts for o in p.confusable_with}
    assert len(pairs) == 4  # gear 2/8, gear 3/7, cover 5/6, housing 5/6
    for step in kb.steps:
        assert step.claims and step.guidance
    for claim in kb.claims:
        for cf in claim.counterfactuals:
            assert cf.family in kb.counterfactual_families
        assert abs(sum(c.weight for c in claim.clauses) - 1.0) < 1e-9
    assert set(kb.role_cues) == set(kb.roles)


def test_unknown_ids_are_named_with_their_path(raw: dict) -> None:
    raw["steps"][1]["preconditions"] = ["S9"]
    raw["steps"][2]["claims"] = ["no_such_claim"]
    raw["parts"][0]["confusable_with"] = ["nope"]
    raw["claims"][0]["entities"]["part"] = "ghost_part"
    raw["claims"][2]["counterfactuals"][0]["claim"] = "ghost_claim"
    errs = errors_of(raw)
    assert any("steps[1].preconditions[0]" in e and "'S9'" in e for e in errs)
    assert any("steps[2].claims[0]" in e and "no_such_claim" in e for e in errs)
    assert any("parts[0].confusable_with[0]" in e for e in errs)
    assert any("claims[0].entities.part" in e and "ghost_part" in e for e in errs)
    assert any("claims[2].counterfactuals[0].claim" in e for e in errs)
    assert all(e.startswith("task.yaml: ") for e in errs)


def test_precondition_cycle(raw: dict) -> None:
    raw["steps"][0]["preconditions"] = ["S4"]
    errs = errors_of(raw)
    assert len([e for e in errs if "precondition cycle" in e]) == 1
    assert any("S1 -> S4 -> S3 -> S2 -> S1" in e or "cycle" in e for e in errs)


def test_self_precondition_is_a_cycle(raw: dict) -> None:
    raw["steps"][1]["preconditions"] = ["S2"]
    assert any("steps[1].preconditions[0]" in e and "cycle" in e for e in errors_of(raw))


def test_role_weights_must_sum_to_one(raw: dict) -> None:
    raw["claims"][2]["clauses"][1]["roles"]["insertion"] = 0.6  # 0.6 + 0.3 + 0.2
    errs = errors_of(raw)
    assert any("claims[2].clauses[1].roles" in e and "sum to 1.1" in e for e in errs)


def test_role_weights_within_tolerance_pass(raw: dict) -> None:
    raw["claims"][2]["clauses"][1]["roles"] = {
        "insertion": 0.5 + 5e-7,
        "slot_relation": 0.3,
        "containment": 0.2,
    }
    assert parse_kb(raw).claim(raw["claims"][2]["id"])


def test_clause_weights_must_sum_to_one(raw: dict) -> None:
    raw["claims"][2]["clauses"][0]["weight"] = 0.7
    assert any("claims[2].clauses" in e and "clause weights" in e for e in errors_of(raw))


def test_roles_outside_vocabulary(raw: dict) -> None:
    raw["claims"][2]["clauses"][0]["roles"] = {"telepathy": 1.0}
    raw["claims"][2]["requirement_prior"]["smell"] = 0.5
    raw["role_cues"]["taste"] = "identity"
    errs = errors_of(raw)
    assert any("claims[2].clauses[0].roles.telepathy" in e for e in errs)
    assert any("claims[2].requirement_prior.smell" in e for e in errs)
    assert any("role_cues.taste" in e for e in errs)


def test_duplicate_ids(raw: dict) -> None:
    raw["parts"].append(copy.deepcopy(raw["parts"][0]))
    raw["steps"].append(copy.deepcopy(raw["steps"][0]))
    raw["claims"].append(copy.deepcopy(raw["claims"][0]))
    errs = errors_of(raw)
    assert any(e.startswith("task.yaml: parts:") and "duplicate part id 'housing_t5'" in e for e in errs)
    assert any("duplicate step id 'S1'" in e for e in errs)
    assert any("duplicate claim id 'housing_placed'" in e for e in errs)


def test_step_with_no_claims(raw: dict) -> None:
    raw["steps"][3]["claims"] = []
    assert any("steps[3].claims" in e and "no claims" in e for e in errors_of(raw))


def test_counterfactual_family_naming_unknown_role(raw: dict) -> None:
    raw["counterfactual_families"]["identity"]["colour_sense"] = 1.0
    assert any("counterfactual_families.identity.colour_sense" in e for e in errors_of(raw))


def test_counterfactual_with_unknown_family(raw: dict) -> None:
    raw["claims"][2]["counterfactuals"][0]["family"] = "mystery"
    assert any("claims[2].counterfactuals[0].family" in e for e in errors_of(raw))


def test_a_slot_position_needs_a_target_and_three_coordinates(raw: dict) -> None:
    assert load_kb(GEARBOX).claim("small_gear_inserted").slot == (-0.030, 0.0, 0.026)
    housing = next(i for i, c in enumerate(raw["claims"]) if c["id"] == "housing_placed")
    raw["claims"][housing]["slot"] = [0.0, 0.0, 0.0]
    assert any(f"claims[{housing}].slot" in e and "target" in e for e in errors_of(raw))
    raw["claims"][housing].pop("slot")
    raw["claims"][2]["slot"] = [0.0, 0.0]
    assert any("claims.2.slot" in e or "claims[2].slot" in e for e in errors_of(raw))


def test_schema_errors_carry_field_paths(raw: dict) -> None:
    raw["claims"][1]["kind"] = "vibes"
    raw["steps"][0]["colour"] = "red"
    errs = errors_of(raw)
    assert any("claims[1].kind" in e for e in errs)
    assert any("steps[0].colour" in e and "Extra inputs" in e for e in errs)


def test_malformed_yaml_names_file_and_line(tmp_path: Path) -> None:
    bad = tmp_path / "broken.yaml"
    bad.write_text("task: x\nroles: [a, b\nparts: []\n")
    with pytest.raises(KBValidationError) as info:
        load_kb(bad)
    (err,) = info.value.errors
    assert err.file == str(bad)
    assert "malformed YAML" in err.message and "line" in err.path


def test_missing_file_is_a_kb_error(tmp_path: Path) -> None:
    with pytest.raises(KBValidationError, match="cannot read file"):
        load_kb(tmp_path / "absent.yaml")


def test_top_level_must_be_mapping(tmp_path: Path) -> None:
    bad = tmp_path / "list.yaml"
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(KBValidationError, match="top level must be a mapping"):
        load_kb(bad)


def test_every_shipped_task_loads() -> None:
    tasks = sorted(GEARBOX.parent.glob("*.yaml"))
    assert len(tasks) >= 2  # a second task proves nothing in code is gearbox-specific
    for path in tasks:
        kb = load_kb(path)
        assert kb.step_claims()


def test_resolve_task_names_and_paths_from_any_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from kb import UnknownTaskError, resolve_task, shipped_task_names

    monkeypatch.chdir(tmp_path)
    assert {"gearbox", "bearing_block"} <= set(shipped_task_names())
    assert resolve_task("bearing_block") == shipped_task("bearing_block")
    assert resolve_task("kb/tasks/gearbox.yaml") == GEARBOX  # the documented path, not from the repo root
    (tmp_path / "kb" / "tasks").mkdir(parents=True)
    local = tmp_path / "kb" / "tasks" / "gearbox.yaml"
    local.write_text("task: local\n")
    assert resolve_task("kb/tasks/gearbox.yaml").resolve() == local  # an existing file wins
    assert resolve_task("other/task.yaml") == Path("other/task.yaml")
    with pytest.raises(UnknownTaskError, match="bearing_block"):
        resolve_task("gerabox")
