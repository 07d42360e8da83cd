"""``--task`` takes a shipped name or a file in every command that reads a KB, from any directory."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from clients.cli import app
from clients.commands._task import task_file, task_source
from kb import load_kb, shipped_task
from tests.inspection.trace_factory import orbit_episode, write_trace

runner = CliRunner()


def test_names_resolve_by_package_location_and_files_stay(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # nowhere near the repository
    assert task_file("gearbox") == shipped_task("gearbox")
    assert task_file(None) == shipped_task("gearbox")
    assert task_file(None, default="bearing_block") == shipped_task("bearing_block")
    own = tmp_path / "mine.yaml"
    assert task_file(str(own)) == own
    assert task_source("s3://bucket/kb/gearbox.yaml") == "s3://bucket/kb/gearbox.yaml"
    assert task_source("gearbox") == str(shipped_task("gearbox"))
    with pytest.raises(typer.Exit) as exc:
        task_file("no_such_task")
    assert exc.value.exit_code == 2


def test_learn_and_evaluate_supervision_accept_a_task_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    roles = load_kb(shipped_task("gearbox")).claim("small_gear_inserted").roles()
    write_trace(tmp_path / "traces", "seek_1", orbit_episode(roles, ["identity_disambiguation", "insertion"]))
    monkeypatch.chdir(tmp_path)
    r = runner.invoke(app, ["learn", "traces", "--task", "gearbox", "-o", "p.json", "--scheduler", "serial"])
    assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "p.json").read_text())["task"] == "gearbox"
    bad = runner.invoke(
        app, ["learn", "traces", "--task", "no_such_task", "-o", "q.json", "--scheduler", "serial"]
    )
    assert bad.exit_code == 2 and "unknown task 'no_such_task'" in bad.output
    assert not (tmp_path / "q.json").exists()


@pytest.mark.parametrize(
    "args",
    [
        ["replay", "trace", "missing.mcap", "-o", "x.mcap", "--task", "no_such_task"],
        ["evaluate", "live", "--out", "x", "--task", "no_such_task"],
        ["sim", "corpus", "--out", "x", "--task", "no_such_task"],
    ],
    ids=["replay", "evaluate-live", "sim-corpus"],
)
def test_unknown_task_names_are_usage_errors(
    args: list[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert "unknown task 'no_such_task'" in r.output
