"""Summaries over seeds: mean and sample sd, the detector.json schema, the table and config checks."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from pydantic import ValidationError

from assistant.perception.metrics import DetectorMetrics
from assistant.twinswap.experiment import ComparisonConfig
from assistant.twinswap.seed_sweep import (
    METRICS,
    DomainInfo,
    SeedRun,
    SweepConfig,
    SweepResult,
    summarise,
    sweep_markdown,
)


def _metrics(v: float) -> DetectorMetrics:
    return DetectorMetrics(
        box_recall=v,
        correct_recall=v / 2,
        matched_acc=0.5,
        hp_err=v / 10,
        correct_f1=v / 3,
        counts={"gt": 40},
    )


def _run(seed: int, v: float) -> SeedRun:
    results = {d: {t: _metrics(v) for t in ("real", "unpaired", "pi_twinswap")} for d in ("same", "shifted")}
    return SeedRun(seed=seed, weights={"real": Path(f"/w/{seed}.pt")}, results=results)


def test_mean_and_sample_sd_over_seeds() -> None:
    summary = summarise([_run(0, 0.2), _run(1, 0.4), _run(2, 0.6)])
    s = summary["shifted"]["pi_twinswap"]["box_recall"]
    assert s.mean == pytest.approx(0.4)
    assert s.sd == pytest.approx(math.sqrt(((0.2**2) * 2) / 2))  # ddof 1: sqrt(0.08 / 2) = 0.2
    assert summary["same"]["real"]["matched_acc"].sd == 0.0  # equal across seeds
    one = summarise([_run(5, 0.3)])
    assert one["same"]["unpaired"]["correct_f1"].sd == 0.0
    assert one["same"]["unpaired"]["correct_f1"].mean == pytest.approx(0.1)
    with pytest.raises(ValueError):
        summarise([])


def _result() -> SweepResult:
    runs = (_run(3, 0.2), _run(4, 0.4))
    info = DomainInfo(export=Path("/d"), world="gearbox", data_seed=3, domain="shifted", images=12, boxes=40)
    return SweepResult(runs=runs, domains={"same": info, "shifted": info}, summary=summarise(list(runs)))


def test_summary_json_schema() -> None:
    table = _result().summary_json()
    assert set(table) == {"same", "shifted"}
    for trainings in table.values():
        assert set(trainings) == {"real", "unpaired", "pi_twinswap"}
        for row in trainings.values():
            assert set(row) == set(METRICS)
            assert all(set(cell) == {"mean", "sd"} for cell in row.values())
    assert table["same"]["real"]["box_recall"] == {"mean": 0.3, "sd": round(math.sqrt(0.02), 4)}
    runs = _result().runs_json()
    assert [r["seed"] for r in runs["runs"]] == [3, 4] and runs["domains"]["shifted"]["images"] == 12


def test_markdown_says_which_data() -> None:
    text = sweep_markdown(_result(), 0.10, 0.50)
    assert "seed(s) 3, 4" in text and "simulated gearbox cell" in text and "12 images, 40 boxes" in text
    assert "Test domain `shifted`" in text and "| PI-TwinSwap | 0.300 ± 0.141 |" in text


def test_config_refuses_duplicate_seeds_and_given_weights_with_many_seeds(tmp_path: Path) -> None:
    base = ComparisonConfig(export=tmp_path, work=tmp_path)
    with pytest.raises(ValidationError, match="distinct"):
        SweepConfig(comparison=base, seeds=(1, 1), domains={"same": tmp_path})
    given = base.model_copy(update={"weights": {"real": tmp_path / "w.pt"}})
    with pytest.raises(ValidationError, match="one seed"):
        SweepConfig(comparison=given, seeds=(0, 1), domains={"same": tmp_path})
    assert SweepConfig(comparison=given, seeds=(0,), domains={"same": tmp_path}).seeds == (0,)
