"""World file loading: the shipped world matches its KB; bad files give errors that name the field."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from clients.sim import (
    AssemblyState,
    CameraSpec,
    Renderer,
    WorldValidationError,
    default_world_path,
    load_world,
)


def _shipped() -> dict:
    return yaml.safe_load(default_world_path().read_text())


def _write(tmp_path: Path, data: dict, name: str = "world.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _errors(path: Path) -> list[str]:
    with pytest.raises(WorldValidationError) as info:
        load_world(path)
    return [f"{e.path}: {e.message}" for e in info.value.errors]


def test_shipped_world_matches_the_kb(world) -> None:
    assert world.name == "gearbox" and world.kb.task == "gearbox"
    assert set(world.spec.parts) == {p.id for p in world.kb.parts}
    assert world.part_ids == [p.id for p in world.kb.parts]
    assert set(world.kb.step_claims()) <= set(world.spec.claims)
    assert world.twins("small_gear_t2") == ["small_gear_t8"]


def test_twins_differ_in_their_identity_detail(world) -> None:
    teeth = {
        pid: next(s.count for s in world.part(pid).shapes if s.type == "teeth")
        for pid in ("small_gear_t2", "small_gear_t8")
    }
    assert teeth == {"small_gear_t2": 12, "small_gear_t8": 14}

    def holes(pid: str, name: str) -> int:
        return len(next(s.positions for s in world.part(pid).shapes if s.name == name))

    assert (holes("cover_t5", "holes"), holes("cover_t6", "holes")) == (4, 6)
    assert (holes("housing_t5", "rim_holes"), holes("housing_t6", "rim_holes")) == (4, 6)
    assert world.part("small_gear_t2").color != world.part("small_gear_t8").color


def test_missing_part_geometry_names_the_part(tmp_path: Path) -> None:
    data = _shipped()
    del data["parts"]["cover_t6"]
    data["kb"] = "gearbox"
    errors = _errors(_write(tmp_path, data))
    assert any(e.startswith("parts:") and "cover_t6" in e for e in errors)


def test_unknown_region_names_the_reveal_path(tmp_path: Path) -> None:
    data = _shipped()
    data["claims"]["cover_seated"]["reveal"]["gap_visibility"][0]["region"] = "no_such_band"
    errors = _errors(_write(tmp_path, data))
    assert any(e.startswith("claims.cover_seated.reveal.gap_visibility[0].region:") for e in errors), errors


def test_step_claim_role_without_region_is_an_error(tmp_path: Path) -> None:
    data = _shipped()
    del data["claims"]["small_gear_inserted"]["reveal"]["identity_disambiguation"]
    errors = _errors(_write(tmp_path, data))
    assert any("claims.small_gear_inserted.reveal" in e and "identity_disambiguation" in e for e in errors)


def test_shape_errors_name_the_field(tmp_path: Path) -> None:
    data = _shipped()
    data["parts"]["cover_t5"]["color"] = [1.5, 0.2, 0.2]
    data["parts"]["small_gear_t2"]["shapes"][1]["count"] = 1
    errors = _errors(_write(tmp_path, data))
    assert any(e.startswith("parts.cover_t5.color") for e in errors), errors
    assert any(e.startswith("parts.small_gear_t2.shapes[1]") and "count" in e for e in errors), errors


def test_unknown_state_in_when_is_reported(tmp_path: Path) -> None:
    data = _shipped()
    data["claims"]["small_gear_inserted"]["reveal"]["insertion"][0]["when"] = ["floating"]
    errors = _errors(_write(tmp_path, data))
    assert any(e.startswith("claims.small_gear_inserted.reveal.insertion[0].when[0]") for e in errors), errors


def test_refuted_by_names_clause_entity_and_state(tmp_path: Path) -> None:
    data = _shipped()
    refuted = data["claims"]["cover_seated"]["refuted_by"]
    refuted["cover_rim"] = [{"part": ["gap"]}]
    refuted["cover_seating"] = [{"part": ["floating"]}, {"fixture": ["gap"]}, {}]
    errors = _errors(_write(tmp_path, data))
    assert any(e.startswith("claims.cover_seated.refuted_by.cover_rim") and "no clause" in e for e in errors)
    assert any(e.startswith("claims.cover_seated.refuted_by.cover_seating[0].part[0]") for e in errors)
    assert any(e.startswith("claims.cover_seated.refuted_by.cover_seating[1].fixture") for e in errors)
    assert any(e.startswith("claims.cover_seated.refuted_by.cover_seating[2]") for e in errors), errors


def test_malformed_yaml_and_missing_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("world: x\nparts: [\n")
    assert any("malformed YAML" in e for e in _errors(bad))
    assert any("cannot read file" in e for e in _errors(tmp_path / "missing.yaml"))


_BRACKET_KB = {
    "task": "bracket", "title": "Bracket on a plate", "roles": ["identity_disambiguation", "contact"],
    "parts": [{"id": "plate", "name": "plate"}, {"id": "bracket", "name": "bracket"}],
    "steps": [
        {"id": "B1", "name": "Place the plate", "guidance": "Put the plate down.", "claims": ["plate_placed"]},
        {"id": "B2", "name": "Mount the bracket", "guidance": "Put the bracket on the plate.",
         "preconditions": ["B1"], "claims": ["bracket_mounted"]},
    ],
    "claims": [
        {"id": "plate_placed", "kind": "installation", "entities": {"part": "plate"},
         "clauses": [{"name": "presence", "weight": 1.0, "roles": {"contact": 1.0}}]},
        {"id": "bracket_mounted", "kind": "installation", "entities": {"part": "bracket", "target": "plate"},
         "clauses": [{"name": "identity", "weight": 0.5, "roles": {"identity_disambiguation": 1.0}},
                     {"name": "seat", "weight": 0.5, "roles": {"contact": 1.0}}]},
    ],
}  # fmt: skip

_BRACKET_WORLD = {
    "world": "bracket", "kb": "bracket.yaml", "look_at": [0.0, 0.0, 0.02],
    "parts": {
        "plate": {"color": [0.5, 0.5, 0.55], "shapes": [{"type": "box", "size": [0.12, 0.08, 0.01], "at": [0, 0, 0.005]}],
                  "regions": {"top": {"type": "rect", "center": [0, 0, 0.0101], "size": [0.1, 0.06]}},
                  "states": {"placed": {}}},
        "bracket": {"color": [0.8, 0.3, 0.2], "shapes": [{"type": "box", "size": [0.03, 0.03, 0.03], "at": [0, 0, 0.015]}],
                    "regions": {"top": {"type": "rect", "center": [0, 0, 0.0301], "size": [0.02, 0.02]},
                                "sides": {"type": "perimeter", "center": [0, 0, 0.003], "size": [0.03, 0.03]}},
                    "states": {"mounted": {"xyz": [0, 0, 0.01]}, "on_table": {"frame": "table", "xyz": [0.15, 0, 0]}}},
    },
    "claims": {
        "plate_placed": {"holds": {"part": ["placed"]}, "sample": {"supported": ["placed"]},
                         "reveal": {"contact": [{"attach": "part", "region": "top"}]}},
        "bracket_mounted": {"holds": {"part": ["mounted"]}, "sample": {"supported": ["mounted"], "contradicted": ["on_table"]},
                            "reveal": {"identity_disambiguation": [{"attach": "part", "region": "top"}],
                                       "contact": [{"attach": "part", "region": "sides", "when": ["mounted"]}]}},
    },
}  # fmt: skip


def test_a_second_assembly_needs_only_a_world_file_and_a_kb(tmp_path: Path) -> None:
    (tmp_path / "bracket.yaml").write_text(yaml.safe_dump(_BRACKET_KB, sort_keys=False))
    world = load_world(_write(tmp_path, _BRACKET_WORLD, "bracket_world.yaml"))
    assert world.kb.task == "bracket" and world.reveal_claims == ["plate_placed", "bracket_mounted"]
    with Renderer(world, 160, 120) as renderer:
        res = renderer.render(AssemblyState(parts={"plate": "placed", "bracket": "mounted"}),
                              CameraSpec.orbit(20, 50, 0.35, target=(0, 0, 0.02)))  # fmt: skip
    assert {"plate", "bracket"} <= set(res.boxes)
    assert res.role_visibility["bracket_mounted"]["identity_disambiguation"] == 1.0


def test_second_assembly_with_a_wrong_kb_reference_is_reported(tmp_path: Path) -> None:
    (tmp_path / "bracket.yaml").write_text(yaml.safe_dump(_BRACKET_KB, sort_keys=False))
    data = dict(_BRACKET_WORLD)
    data["parts"] = {k: v for k, v in _BRACKET_WORLD["parts"].items() if k != "bracket"}
    errors = _errors(_write(tmp_path, data, "w.yaml"))
    assert any("bracket" in e and e.startswith("parts:") for e in errors)
