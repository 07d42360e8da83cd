"""``inspect-assist intents train``: a head from dev paraphrases, usable by the parser; clean errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from typer.testing import CliRunner

from assistant.speech.intents import IntentClassifier, IntentHead, IntentParser, MiniLMEncoder
from clients.cli import app
from kb import load_kb

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[2]
BRACKET = ROOT / "tests" / "data" / "bracket.yaml"


def test_train_writes_a_head_the_parser_uses(tmp_path: Path) -> None:
    out = tmp_path / "head.npz"
    result = runner.invoke(
        app, ["intents", "train", "--out", str(out), "--task", str(BRACKET), "--seeds", "0"]
    )
    assert result.exit_code == 0, result.output
    head = IntentHead.load(out)
    assert head.info is not None and head.info["tasks"] == ["bracket"] and head.info["seeds"] == [0]
    assert head.info["trained_on"].startswith("dev paraphrases") and head.info["train_accuracy"] > 0.9
    parser = IntentParser(load_kb(BRACKET), classifier=IntentClassifier(MiniLMEncoder(), head))
    assert parser.parse("what do I do next?").name == "next_step"


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "clients.cli", "intents", "train", *args],
        capture_output=True,
        text=True,
        cwd=cwd,  # works from any directory
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "HF_HUB_OFFLINE": "1"},
        timeout=120,
    )


def test_bad_arguments_are_one_line_usage_errors(tmp_path: Path) -> None:
    proc = _cli("--out", str(tmp_path / "h.npz"), "--seeds", "x", cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.strip().count("\n") == 0 and "bad --seeds" in proc.stderr
    proc = _cli("--out", str(tmp_path / "h.bin"), cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.strip().count("\n") == 0 and "must end in .npz" in proc.stderr
