"""The simulated cell as a robot adapter, the hard lattice setting, and the robot-side commands."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from clients.cli import app
from clients.sim import SimWorld
from clients.sim.grading import grade_claim
from clients.sim.lattice import LatticeConfig, _tightened, draw_setup_state
from clients.sim.robot import SimRobot, sim_lattice_spec
from inspection.robots import NoMotionRobot, RobotAdapter, RobotError
from protocols import LatticeSpec, LatticeViewSpec

runner = CliRunner()


def _decode(jpeg: bytes) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert img is not None
    return img


def test_sim_robot_renders_from_the_chosen_view(world: SimWorld) -> None:
    state, _ = draw_setup_state(world, "S2", "small_gear_inserted", LatticeConfig(), np.random.default_rng(0))
    robot = SimRobot(world, state, robot_id="arm", start_view="V0")
    try:
        assert isinstance(robot, RobotAdapter)
        assert robot.lattice.ids == ["V0", "V1", "V2", "V3", "V4", "V5"]
        here = robot.observe()
        there = robot.move_to_view(robot.lattice.view("V5"))
        assert here.view_id == "V0" and there.view_id == "V5" and robot.current_view == "V5"
        assert here.camera.source == "known" and here.camera.quality == 1.0
        assert here.camera.azimuth_deg == pytest.approx(
            -45.0, abs=8
        ) and here.camera.elevation_deg == pytest.approx(30.0, abs=3)
        assert there.camera.azimuth_deg == pytest.approx(
            45.0, abs=8
        ) and there.camera.elevation_deg == pytest.approx(60.0, abs=3)
        a, b = _decode(here.jpeg), _decode(there.jpeg)
        assert a.shape == (240, 320, 3) and np.abs(a.astype(int) - b.astype(int)).mean() > 5  # another view
        with pytest.raises(RobotError):
            robot.move_to_view(LatticeViewSpec(id="V9", yaw_deg=10, elevation_deg=10))
    finally:
        robot.close()


def test_lattice_spec_of_the_cell(world: SimWorld) -> None:
    spec = sim_lattice_spec(world)
    assert spec.ids == LatticeSpec.grid().ids and spec.intrinsics is not None and spec.intrinsics.width == 320
    assert all(v.pose is not None for v in spec.views)


def test_no_motion_robot_refuses_to_move() -> None:
    robot = NoMotionRobot("fixed", LatticeSpec.grid())
    with pytest.raises(RobotError):
        robot.observe()
    with pytest.raises(RobotError):
        robot.move_to_view(LatticeSpec.grid().views[1])
    robot.ask_human("look at the gear")
    assert robot.asked == ["look at the gear"]


def test_hard_setting_from_the_world_file(world: SimWorld) -> None:
    hard = LatticeConfig.hard(world, n_setups=4, seed=3)
    assert hard.required_scale > 1.0 and hard.min_occluders >= 1 and hard.n_setups == 4
    with pytest.raises(ValueError):
        LatticeConfig(required_scale=0.5)
    with pytest.raises(ValueError):
        LatticeConfig(min_occluders=3, max_occluders=2)


def test_tighter_reveal_regions_never_raise_a_grade(world: SimWorld) -> None:
    from types import SimpleNamespace

    _R = SimpleNamespace(  # a render result with known strengths (coverage / required, unclipped)
        role_visibility={"small_gear_inserted": {"identity_disambiguation": 1.0, "insertion": 1.0}},
        role_strength={"small_gear_inserted": {"identity_disambiguation": 1.1, "insertion": 2.4}},
    )

    tight = _tightened(_R, 1.2)  # type: ignore[arg-type]
    vis = tight["small_gear_inserted"]
    assert vis["identity_disambiguation"] == pytest.approx(1.1 / 1.2) and vis["insertion"] == 1.0
    assert _tightened(_R, 1.0) is _R.role_visibility  # type: ignore[arg-type]
    claim = world.kb.claim("small_gear_inserted")
    assert grade_claim(claim, _R.role_visibility["small_gear_inserted"]).grade == 2
    assert grade_claim(claim, vis).grade == 1  # the identity clause is no longer decidable


def test_robot_commands_reject_bad_usage(tmp_path: Path) -> None:
    res = runner.invoke(app, ["worker", "--site", "cell1", "--robot", "arm9"])
    assert res.exit_code == 2 and "--robot (command line): robot" in res.output
    res = runner.invoke(app, ["worker", "--site", "cell1", "--robot", "none", "--zenoh-connect", "nonsense"])
    assert res.exit_code == 2 and "Traceback" not in res.output
    res = runner.invoke(
        app, ["worker", "--site", "cell1", "--robot", "none", "--policy", str(tmp_path / "no.json")]
    )
    assert res.exit_code == 1 and "no such policy file" in res.output
    res = runner.invoke(
        app, ["evaluate", "inspection", "--seed", "1", "--out", str(tmp_path), "--lattice", "soft"]
    )
    assert res.exit_code == 2 and "--lattice must be" in res.output


def test_bench_selection_prints_percentiles(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    res = runner.invoke(
        app,
        [
            "bench",
            "selection",
            "--runs",
            "20",
            "--candidates",
            "500",
            "--dense-runs",
            "5",
            "--json",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "p50" in res.output and "p95" in res.output and out.is_file()


def test_sim_lattice_hard_flag(tmp_path: Path) -> None:
    res = runner.invoke(
        app, ["sim", "lattice", "--n", "1", "--seed", "4", "--out", str(tmp_path), "--quiet", "--hard"]
    )
    assert res.exit_code == 0, res.output
    cfg = json.loads((tmp_path / "lattice.json").read_text())["config"]
    assert cfg["required_scale"] > 1.0 and cfg["min_occluders"] >= 1


def test_the_simulated_cell_renders_a_given_assembly_state(tmp_path: Path) -> None:
    from clients.commands.inspection import _robot

    scene = tmp_path / "scene.json"
    parts = {
        "housing_t5": "placed",
        "small_gear_t2": "inserted",
        "large_gear_t3": "inserted",
        "cover_t5": "seated",
    }
    scene.write_text(json.dumps({"parts": parts}))
    robot = _robot("sim", "arm1", None, 0, LatticeSpec.grid(), scene)
    assert robot._state.parts == parts  # the operator's scene, not a drawn setup
    seated = robot.observe()
    scene.write_text(json.dumps({"parts": {**parts, "cover_t5": "on_table"}}))
    on_table = _robot("sim", "arm1", None, 0, LatticeSpec.grid(), scene).observe()
    assert np.abs(_decode(seated.jpeg).astype(int) - _decode(on_table.jpeg).astype(int)).mean() > 1.0


def test_a_bad_assembly_state_file_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    for text, expect in [
        ("{not json", "bad.json"),
        (json.dumps({"parts": {"housing_t5": "flying"}}), "bad.json: "),
    ]:
        bad.write_text(text)
        res = runner.invoke(app, ["worker", "--site", "cell1", "--robot", "sim", "--sim-state", str(bad)])
        assert res.exit_code == 1 and expect in res.output and "Traceback" not in res.output
        assert len(res.output.strip().splitlines()) == 1
    res = runner.invoke(
        app, ["worker", "--site", "cell1", "--robot", "sim", "--sim-state", str(tmp_path / "no.json")]
    )
    assert res.exit_code == 2 and "cannot read" in res.output
