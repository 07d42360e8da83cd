"""detector predict / eval (on already-trained weights) and bench perception, run through the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
from typer.testing import CliRunner

from assistant.perception import DEFAULT_WEIGHTS
from clients.cli import app
from tests.assistant.perception.rendered import render

runner = CliRunner()


def test_predict_prints_detections(tmp_path: Path) -> None:
    res = render({"housing_t5": "placed", "large_gear_t3": "inserted"})
    img = tmp_path / "frame.jpg"
    cv2.imwrite(str(img), cv2.cvtColor(res.rgb, cv2.COLOR_RGB2BGR))
    out = runner.invoke(app, ["detector", "predict", str(img)])
    assert out.exit_code == 0, out.output
    rows = [json.loads(line) for line in out.output.splitlines() if line.startswith("{")]
    assert rows and {"label", "box", "class_probs", "identity_margin", "presence_energy"} <= set(rows[0])


def test_predict_bad_image_is_a_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "x.jpg"
    bad.write_text("nope")
    out = runner.invoke(app, ["detector", "predict", str(bad)])
    assert out.exit_code == 1 and "cannot read image" in out.output


def test_eval_with_trained_weights_writes_the_table(tmp_path: Path) -> None:
    from clients.sim import default_world_path, load_world
    from clients.sim.dataset import DatasetConfig, export_dataset

    data = tmp_path / "data"
    export_dataset(
        load_world(default_world_path()),
        data,
        DatasetConfig(n_images=40, seed=3, split_fracs=(0.5, 0.1, 0.4)),
    )
    w = str(DEFAULT_WEIGHTS)
    args = ["detector", "eval", "--out", str(tmp_path / "eval"), "--data", str(data), "--composed", "2"]
    args += ["--weights-real", w, "--weights-unpaired", w, "--weights-pi", w]
    out = runner.invoke(app, args)
    assert out.exit_code == 0, out.output
    table = json.loads((tmp_path / "eval" / "detector.json").read_text())
    assert set(table) == {"same", "shifted"}
    for trainings in table.values():
        assert set(trainings) == {"real", "unpaired", "pi_twinswap"}
        for row in trainings.values():
            assert set(row) == {"box_recall", "correct_recall", "matched_acc", "hp_err", "correct_f1"}
            assert 0.0 <= row["correct_recall"]["mean"] <= row["box_recall"]["mean"] <= 1.0
            assert row["box_recall"]["sd"] == 0.0  # one seed
        assert trainings["real"] == trainings["pi_twinswap"]  # same weights, same numbers
    assert "| PI-TwinSwap |" in (tmp_path / "eval" / "detector.md").read_text()


def test_eval_missing_weights_is_a_clear_error(tmp_path: Path) -> None:
    out = runner.invoke(
        app, ["detector", "eval", "--out", str(tmp_path), "--weights-pi", str(tmp_path / "no.pt")]
    )
    assert out.exit_code == 1 and "weights not found" in out.output


def test_bench_perception_prints_percentiles(tmp_path: Path) -> None:
    out = runner.invoke(
        app, ["bench", "perception", "--frames", "4", "--warmup", "1", "--json", str(tmp_path / "b.json")]
    )
    assert out.exit_code == 0, out.output
    figures = json.loads((tmp_path / "b.json").read_text())
    assert figures["frames"] == 4 and figures["evidence_ms_p95"] >= figures["evidence_ms_p50"] > 0
    assert figures["backend"] == "onnxruntime"


def test_bench_perception_runs_the_torch_backend_and_refuses_an_unknown_one(tmp_path: Path) -> None:
    args = ["bench", "perception", "--frames", "2", "--warmup", "0", "--json", str(tmp_path / "t.json")]
    out = runner.invoke(app, [*args, "--backend", "torch"])
    assert out.exit_code == 0, out.output
    assert json.loads((tmp_path / "t.json").read_text())["backend"] == "torch"
    bad = runner.invoke(app, [*args, "--backend", "tensorrt"])
    assert bad.exit_code == 2 and "--backend must be onnxruntime or torch" in bad.output
    int8 = runner.invoke(app, [*args, "--precision", "int8"])
    assert int8.exit_code == 0, int8.output
    assert json.loads((tmp_path / "t.json").read_text())["precision"] == "int8"
    mixed = runner.invoke(app, [*args, "--precision", "int8", "--backend", "torch"])
    assert mixed.exit_code == 2 and "int8 with --backend onnxruntime" in mixed.output


def test_quantize_refuses_too_few_calibration_images(tmp_path: Path) -> None:
    images = tmp_path / "export" / "images" / "train"
    images.mkdir(parents=True)
    out = runner.invoke(
        app, ["detector", "quantize", "--data", str(tmp_path / "export"), "--out", str(tmp_path / "q.onnx")]
    )
    assert out.exit_code == 1 and "at least 4 are needed" in out.output
    assert not (tmp_path / "q.onnx").exists()
