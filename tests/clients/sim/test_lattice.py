"""Lattice setups: step assignment like the paper, grade-2 guarantee, determinism, any lattice."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from clients.sim import LatticeConfig, lattice_views, run_lattice
from clients.sim.lattice import assign_steps
from clients.sim.lattice_report import summary_rows, summary_stats, write_summary

SMALL = LatticeConfig(n_setups=8, seed=3, eval_fraction=0.75)


@pytest.fixture(scope="module")
def lattice_dir(world, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("lat")
    write_summary(out, world, run_lattice(world, out, SMALL))
    return out


def test_step_assignment_matches_the_paper(world) -> None:
    steps = assign_steps(world, LatticeConfig(), np.random.default_rng(0))
    counts = Counter(steps)
    assert len(steps) == 60 and counts["S1"] == 38
    assert sorted(counts[s] for s in ("S2", "S3", "S4")) == [7, 7, 8]


def test_default_views_are_the_reference_lattice() -> None:
    views = [(v.id, v.yaw_deg, v.elevation_deg) for v in lattice_views(LatticeConfig())]
    assert views == [
        ("V0", -45, 30),
        ("V1", 0, 30),
        ("V2", 45, 30),
        ("V3", -45, 60),
        ("V4", 0, 60),
        ("V5", 45, 60),
    ]


def test_lattice_json_and_images(lattice_dir: Path) -> None:
    doc = json.loads((lattice_dir / "lattice.json").read_text())
    assert doc["n_setups"] == 8 and len(doc["views"]) == 6 and len(doc["setups"]) == 8
    assert {"pose", "intrinsics", "yaw_deg", "elevation_deg"} <= set(doc["views"][0])
    for setup in doc["setups"]:
        assert setup["claim"] in {
            "housing_placed",
            "small_gear_inserted",
            "large_gear_inserted",
            "cover_seated",
        }
        assert setup["outcome"] in {"supported", "contradicted"}
        for view in setup["views"]:
            assert (lattice_dir / view["image"]).is_file()
            assert set(view["grades"]) >= {setup["claim"]} and view["grade"] in (0, 1, 2)
            assert view["grade"] == view["grades"][setup["claim"]]
        grades = [v["grade"] for v in setup["views"]]
        assert (
            setup["best_view"] == setup["views"][int(np.argmax(grades))]["view"]
            or grades.count(max(grades)) > 1
        )
        if setup["evaluated"]:  # every evaluated setup has a grade-2 view
            assert setup["grade2_views"] and max(grades) == 2
    summary = (lattice_dir / "summary.md").read_text()
    assert "How often each view is the best one" in summary and "| V5 |" in summary


def test_lattice_is_deterministic_for_a_seed(world, lattice_dir: Path) -> None:
    again = run_lattice(world, None, SMALL)
    doc = json.loads((lattice_dir / "lattice.json").read_text())
    assert [s.claim_grades for s in again.setups] == [[v["grade"] for v in s["views"]] for s in doc["setups"]]
    assert [s.state.parts for s in again.setups] == [s["state"]["parts"] for s in doc["setups"]]


def test_any_lattice_is_accepted(world) -> None:
    cfg = LatticeConfig(
        n_setups=3, seed=1, yaw_deg=(-60.0, -20.0, 20.0, 60.0), elevation_deg=(45.0,), eval_fraction=1.0
    )
    result = run_lattice(world, None, cfg)
    assert [v.id for v in result.views] == ["V0", "V1", "V2", "V3"]
    assert all(len(s.grades) == 4 for s in result.setups)
    rows = summary_rows(result)
    assert sum(r.best for r in rows) == summary_stats(result)["evaluated"] == 3


def test_bad_lattice_config_is_rejected() -> None:
    with pytest.raises(ValueError, match="elevations"):
        LatticeConfig(elevation_deg=(95.0,))
    with pytest.raises(ValueError, match="at least one"):
        LatticeConfig(yaw_deg=())


def test_each_view_keeps_its_depth_and_the_replay_reads_it(lattice_dir: Path) -> None:
    """The robot camera's depth travels with each view (uint16 mm) and comes back in metres on the
    observation, for the start view's line-of-sight prediction."""
    import cv2

    from clients.inspection_replay import setups_from_lattice
    from clients.sim.lattice import depth_path

    doc = json.loads((lattice_dir / "lattice.json").read_text())
    view = doc["setups"][0]["views"][0]
    raw = cv2.imread(str(lattice_dir / depth_path(view["image"])), cv2.IMREAD_UNCHANGED)
    assert raw is not None and raw.dtype == np.uint16 and raw.shape == (SMALL.height, SMALL.width)
    lattice, setups = setups_from_lattice(lattice_dir, evaluated_only=False)
    depth = setups[0].views.start_view(0).depth
    assert depth is not None and depth.shape == raw.shape
    centre = depth[SMALL.height // 2, SMALL.width // 2]  # the workpiece, about radius_m away
    assert 0.3 < float(centre) < lattice.radius_m + 0.05
    assert np.isnan(depth[raw == 0]).all()
