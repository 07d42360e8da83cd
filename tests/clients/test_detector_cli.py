"""detector export / eval --seeds --domains / score, end to end on a tiny rendered export."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from assistant.perception import DEFAULT_WEIGHTS
from clients.cli import app

runner = CliRunner()
METRICS = {"box_recall", "correct_recall", "matched_acc", "hp_err", "correct_f1"}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    data = tmp_path_factory.mktemp("tiny") / "data"
    args = ["detector", "export", "--out", str(data), "--n", "36", "--seed", "2", "--split", "0.5,0.15,0.35"]
    out = runner.invoke(app, [*args, "--width", "96", "--height", "72"])
    assert out.exit_code == 0, out.output
    return data


def test_eval_over_two_seeds_and_both_domains(tiny: Path, tmp_path: Path) -> None:
    w = str(DEFAULT_WEIGHTS)  # fine-tuned one epoch per seed: seeds give different students
    args = ["detector", "eval", "--out", str(tmp_path), "--data", str(tiny), "--seed", "2", "--seeds", "2"]
    args += ["--domains", "same,shifted", "--student", w, "--teacher", w, "--epochs", "1"]
    args += ["--finetune-epochs", "1", "--imgsz", "96", "--batch", "4", "--composed", "4", "--workers", "0"]
    out = runner.invoke(app, args)
    assert out.exit_code == 0, out.output
    table = json.loads((tmp_path / "detector.json").read_text())
    assert set(table) == {"same", "shifted"}
    for trainings in table.values():
        assert set(trainings) == {"real", "unpaired", "pi_twinswap"}
        for row in trainings.values():
            assert set(row) == METRICS
            for cell in row.values():
                assert set(cell) == {"mean", "sd"} and 0.0 <= cell["mean"] <= 1.0 and cell["sd"] >= 0.0
    assert any(cell["sd"] > 0 for t in table.values() for row in t.values() for cell in row.values())
    runs = json.loads((tmp_path / "detector_runs.json").read_text())
    assert [r["seed"] for r in runs["runs"]] == [2, 3]
    assert runs["runs"][0]["weights"]["real"] != runs["runs"][1]["weights"]["real"]
    assert runs["domains"]["shifted"]["domain"] == "shifted"
    assert runs["domains"]["shifted"]["boxes"] == runs["domains"]["same"]["boxes"] > 0  # same scenes
    md = (tmp_path / "detector.md").read_text()
    assert "seed(s) 2, 3" in md and "Test domain `shifted`" in md and "simulated gearbox cell" in md
    shifted = tmp_path / "data_shifted"  # rendered as the given export's twin
    for label in sorted(tiny.glob("labels/test/*.txt")):
        assert (shifted / "labels" / "test" / label.name).read_text() == label.read_text()


def test_score_reports_each_domain(tiny: Path, tmp_path: Path) -> None:
    out = runner.invoke(
        app, ["detector", "score", "--out", str(tmp_path), "--data", str(tiny), "--imgsz", "96"]
    )
    assert out.exit_code == 0, out.output
    rows = json.loads((tmp_path / "score.json").read_text())["domains"]
    assert set(rows) == {"same", "shifted"}
    assert rows["same"]["images"] == rows["shifted"]["images"] > 0
    assert rows["same"]["counts"]["gt"] == rows["shifted"]["counts"]["gt"]
    assert set(rows["shifted"]) >= METRICS
    assert "| shifted |" in (tmp_path / "score.md").read_text()


def test_usage_errors_exit_2(tmp_path: Path) -> None:
    w = str(DEFAULT_WEIGHTS)
    many = runner.invoke(
        app, ["detector", "eval", "--out", str(tmp_path), "--seeds", "3", "--weights-real", w]
    )
    assert many.exit_code == 2 and "--seeds 1" in many.output
    bad = runner.invoke(app, ["detector", "eval", "--out", str(tmp_path), "--domains", "same,cloudy"])
    assert bad.exit_code == 2 and "bad --domains" in bad.output
    domain = runner.invoke(app, ["detector", "export", "--out", str(tmp_path), "--domain", "cloudy"])
    assert domain.exit_code == 2 and "domain must be one of" in domain.output
    split = runner.invoke(app, ["detector", "export", "--out", str(tmp_path), "--split", "0.5,0.5"])
    assert split.exit_code == 2 and "bad --split" in split.output


def test_shifted_twin_needs_the_export_settings(tmp_path: Path) -> None:
    data = tmp_path / "data"
    (data / "images" / "test").mkdir(parents=True)
    (data / "data.yaml").write_text("names: {0: a}\n")
    out = runner.invoke(app, ["detector", "score", "--out", str(tmp_path / "o"), "--data", str(data)])
    assert out.exit_code == 1 and "--data-shifted" in out.output
