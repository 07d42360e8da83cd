"""Training data, training and scoring of the slot-identity crop classifier."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from assistant.perception.slot_identity import SlotIdentityClassifier, SlotIdentityConfig
from assistant.twinswap.slot_identity_training import (
    CropSet,
    SlotIdentityTrainConfig,
    collect_crops,
    families_of,
    score_slot_identity,
    train_slot_identity,
)
from clients.cli import app
from clients.sim import SessionConfig, render_session
from kb import load_kb, shipped_task

KB = load_kb(shipped_task("gearbox"))


def test_families_are_the_kbs_look_alike_groups() -> None:
    fams = families_of(KB)
    assert {frozenset(f) for f in fams} == {
        frozenset([p.id, *p.confusable_with]) for p in KB.parts if p.confusable_with
    }
    assert all(len(f) == 2 for f in fams)


def _discs(n: int, seed: int, parts: tuple[str, ...], a: str, b: str) -> CropSet:
    """Crops of a look-alike pair that differ in detail only: a disc with 6 or 8 notches."""
    rng = np.random.default_rng(seed)
    imgs, labels, states = [], [], []
    for i in range(n):
        img = rng.normal(110, 10, size=(32, 32, 3)).clip(0, 255).astype(np.uint8)
        cx, cy = 16 + rng.integers(-2, 3), 16 + rng.integers(-2, 3)
        shade = int(rng.integers(150, 230))
        cv2.circle(img, (int(cx), int(cy)), 11, (shade, shade, shade // 2), -1)
        notches = 6 if i % 2 == 0 else 8
        for k in range(notches):
            ang = 2 * np.pi * k / notches + rng.uniform(0, 0.3)
            cv2.circle(img, (int(cx + 9 * np.cos(ang)), int(cy + 9 * np.sin(ang))), 2, (20, 20, 20), -1)
        high = (i // 2) % 2 == 1  # sitting high: a bright band under the disc
        if high:
            cv2.rectangle(img, (4, 27), (28, 30), (250, 250, 250), -1)
        imgs.append(img)
        labels.append(parts.index(a if notches == 6 else b))
        states.append("partial" if high else "inserted")
    asserted = tuple("inserted" if a in f else None for f in families_of(KB))
    return CropSet(np.stack(imgs), np.asarray(labels), np.ones(n, bool), parts, np.asarray(states), asserted)


def test_training_learns_a_detail_and_scoring_reports_it_per_family(tmp_path) -> None:
    parts = tuple(p for f in families_of(KB) for p in f)
    a, b = "small_gear_t2", "small_gear_t8"
    cfg = SlotIdentityTrainConfig(crop=32, epochs=6, batch=32, lr=5e-3, threads=1)
    out = tmp_path / "clf.pt"
    model = train_slot_identity(KB, _discs(384, 0, parts, a, b), out, cfg, source="discs")
    assert model.crop == 32 and model.source == "discs"
    scores = score_slot_identity(out, _discs(120, 1, parts, a, b))
    fam = scores[f"{a}/{b}"]["slot"]
    assert fam["crops"] == {a: 60, b: 60}
    assert fam["balanced_accuracy"] > 0.9
    state = scores[f"{a}/{b}"]["state"]
    assert state["asserted"] == "inserted"
    assert state["in_slot"]["inserted"]["accuracy"] > 0.9 and state["in_slot"]["partial"]["accuracy"] > 0.9
    other = next(v for k, v in scores.items() if a not in k)
    assert other["all"]["balanced_accuracy"] is None  # no crop of that family: not measured
    clf = SlotIdentityClassifier(SlotIdentityConfig(weights=out))
    assert not clf.shipped and clf.model.parts == parts
    assert clf.model.states == tuple("inserted" if a in f else None for f in families_of(KB))
    _, belief = clf.read(_discs(8, 2, parts, a, b).images, [a] * 8)
    assert np.isfinite(belief).all()
    _, none = clf.read(_discs(2, 2, parts, a, b).images, ["cover_t5"] * 2)
    assert np.isnan(none).all()  # a family without a state head reads nothing


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    root = tmp_path_factory.mktemp("sessions")
    render_session("s", root, seed=3, random=True, duration_s=3.0, config=SessionConfig(fps=2.0))
    return root


def test_crops_come_from_a_rendered_sessions_truth_boxes(session) -> None:
    data = collect_crops(KB, [session], [], SlotIdentityTrainConfig(), jitter=False)
    truth = [json.loads(line) for line in (session / "s" / "truth.jsonl").read_text().splitlines()]
    parts = {p for f in families_of(KB) for p in f}
    expected = sum(
        1
        for fr in truth
        for p, b in fr["boxes"].items()
        if p in parts and b and min(b[2] - b[0], b[3] - b[1]) >= 10
    )
    assert len(data) == expected > 0
    assert data.images.shape[1:] == (64, 64, 3)
    again = collect_crops(KB, [session / "s"], [], SlotIdentityTrainConfig(), jitter=False)
    assert np.array_equal(again.images, data.images)  # a session folder or a folder of them


def test_a_folder_without_sessions_is_a_one_line_error(tmp_path) -> None:
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no crops"):
        collect_crops(KB, [tmp_path / "empty"], [])
    with pytest.raises(ValueError, match="not a rendered session folder"):
        collect_crops(KB, [tmp_path / "missing"], [])
    with pytest.raises(ValueError, match="not a dataset export"):
        collect_crops(KB, [], [tmp_path / "empty"])


def test_the_cli_trains_scores_held_out_sessions_and_fails_in_one_line(session, tmp_path) -> None:
    runner = CliRunner()
    bad = runner.invoke(app, ["detector", "identity", "-o", str(tmp_path / "x.pt")])
    assert bad.exit_code == 2 and "--sessions" in bad.output
    out = tmp_path / "clf.pt"
    res = runner.invoke(app, ["detector", "identity", "--sessions", str(session), "--test", str(session),
                              "--epochs", "1", "-o", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    report = json.loads(out.with_suffix(".pt.json").read_text())
    assert report["train_crops"] > 0 and str(session) in report["test"]
    assert "held out" in res.output
