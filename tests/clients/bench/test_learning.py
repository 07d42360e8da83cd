"""The fit-time benchmark's record replication and timing (clients.bench.learning), and its command."""

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from clients.bench.learning import replicate_records, time_fit
from clients.cli import app
from inspection.learn import load_kb_source
from kb import load_kb, shipped_task
from protocols import PolicyRecord
from tests.inspection.trace_factory import orbit_episode, write_trace


def _record(session: str, episode: str) -> PolicyRecord:
    return PolicyRecord(
        session=session, episode=episode, claim="small_gear_inserted", role="insertion", outcome="view_transferable",
        reason="camera_motion", transfer=0.9, transfer_as_camera=0.9, rho=0.9, importance=1.0, gain=0.4,
        w_pi=0.3, w_pi_as_camera=0.3, w_r=0.9, d_azimuth_rad=0.7, d_elevation_rad=0.1, quality=0.8,
        signed_gain=0.3, geo_weight=0.8,
    )  # fmt: skip


def test_replication_keeps_the_mix_in_new_sessions_and_episodes() -> None:
    base = [_record("a", "a:1"), _record("a", "a:2"), _record("b", "b:1")]
    out = replicate_records(base, 8)
    assert len(out) == 8 and out[:3] == base
    assert [r.session for r in out[3:]] == ["a#1", "a#1", "b#1", "a#2", "a#2"]
    assert [r.episode for r in out[3:5]] == ["a:1#1", "a:2#1"]
    assert len({(r.session, r.episode) for r in out}) == 8  # every copy is its own transition
    assert replicate_records(base, 2) == base[:2]
    with pytest.raises(ValueError, match="no records"):
        replicate_records([], 5)
    with pytest.raises(ValueError, match=">= 1"):
        replicate_records(base, 0)


def test_time_fit_times_each_part_of_the_reduce_step() -> None:
    kb = load_kb_source(str(shipped_task("gearbox")))
    t = time_fit(kb, replicate_records([_record("a", "a:1"), _record("b", "b:1")], 40))
    assert t.records == 40 and t.sessions == 40  # 20 copies of two one-record sessions
    assert min(t.calibrate_requirements_s, t.calibrate_kernel_s, t.fit_s) > 0
    assert t.as_dict()["total_s"] == pytest.approx(t.total_s, abs=1e-3)


def test_bench_learn_records_command_writes_both_tables(tmp_path: Path) -> None:
    roles = load_kb(shipped_task("gearbox")).claim("small_gear_inserted").roles()
    write_trace(
        tmp_path / "corpus" / "traces",
        "seek_1",
        orbit_episode(roles, ["identity_disambiguation", "insertion"]),
    )
    out = tmp_path / "learn.json"
    args = ["bench", "learn", "--corpus", str(tmp_path / "corpus"), "--hours", "0.01", "--records", "10,50",
            "--scheduler", "serial", "--out", str(out)]  # fmt: skip
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    assert [row["records"] for row in doc["by_record_count"]] == [10, 50]
    assert len(doc["by_trace_hours"]) == 1 and doc["by_trace_hours"][0]["wall_p50_s"] > 0
    assert "fit time against role records" in r.output
    bad = CliRunner().invoke(
        app, ["bench", "learn", "--corpus", str(tmp_path / "corpus"), "--records", "ten"]
    )
    assert bad.exit_code == 2 and "--records" in bad.output
