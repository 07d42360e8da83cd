"""Worker settings: defaults < file < environment < flags, errors naming the source."""

from __future__ import annotations

from pathlib import Path

import pytest

from inspection.worker_settings import WorkerSettings
from protocols.settings import SettingsError, load_settings


def test_layers_and_errors(tmp_path: Path) -> None:
    default = load_settings(WorkerSettings, env={})
    assert default.site == "local" and default.zenoh.mode == "client" and default.selection.tau_view == 0.02
    f = tmp_path / "w.yaml"
    f.write_text(
        "site: cell9\nqueue_size: 8\nselection: {lambda_d: 0.1}\nline_of_sight: {workpiece_height_m: 0.2}\n"
    )
    env = {"INSPECT_ROBOT_ID": "arm7", "INSPECT_ZENOH_CONNECT": "tcp/127.0.0.1:7450,tcp/127.0.0.1:7451"}
    cfg = load_settings(WorkerSettings, file=f, env=env, flags={"queue_size": 4, "site": None})
    assert (cfg.site, cfg.robot_id, cfg.queue_size) == ("cell9", "arm7", 4)
    assert cfg.zenoh.connect == ["tcp/127.0.0.1:7450", "tcp/127.0.0.1:7451"]
    wc = cfg.worker_config()
    assert wc.site == "cell9" and wc.selection.lambda_d == 0.1 and wc.queue_size == 4
    assert (
        wc.line_of_sight.workpiece_height_m == 0.2
        and default.worker_config().line_of_sight.workpiece_height_m == 0.075
    )
    with pytest.raises(SettingsError, match="workpiece_height_m"):
        load_settings(WorkerSettings, env={"INSPECT_LINE_OF_SIGHT__WORKPIECE_HEIGHT_M": "-1"})
    with pytest.raises(SettingsError, match="INSPECT_ROBOT"):
        load_settings(WorkerSettings, env={"INSPECT_ROBOT": "arm9"})
