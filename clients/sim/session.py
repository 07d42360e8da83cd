"""Operator session export: egocentric frames, poses, the audio track and honest ground truth.

Output (``DIR/NAME/``, the shared contract): ``session.json`` (frames with file, pose, object-relative
azimuth/elevation; dialogue with text, WAV file and expected intent), ``frames/NNNNNN.jpg``,
``audio.wav`` (16 kHz mono PCM16), ``annotations.jsonl`` and ``truth.jsonl``.

Ground truth is computed, never scripted: for every step claim and frame, the *truth* is the
world file's ``holds`` condition on the current assembly state, and the *observable* state is that
truth when the frame grades 2 for the claim (every clause decidable from that image,
``clients.sim.grading``), "contradicted" for a false claim whose false clause the frame decides
(world file ``refuted_by``; ``grading.observable_state``), and ``insufficient`` otherwise. ``annotations.jsonl`` has one row per claim
at t = 0 (reason ``initial``) and one row whenever a claim's observable state changes, with the
reason taken from what changed since the previous frame, in this priority: ``state_change`` (a part
changed state or is being carried), ``object_reorientation`` (the workpiece was handled),
``occlusion`` (a hand pass is active or just ended), ``zoom`` (an approach segment),
``camera_motion`` (any other head motion); a claim that becomes decidable again with a different
truth than when it was last decided (it changed while unobserved) gets ``state_change``. Spoken confirmations and corrections add rows with
reason ``confirmation`` / ``correction`` carrying the claim's true state at that moment.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from clients.sim._audio import (
    AUDIO_DIR,
    SAMPLE_RATE,
    Utterance,
    load_manifest,
    mix_track,
    read_wav,
    write_wav,
)
from clients.sim._timeline import FrameSpec, Timeline
from clients.sim._world import SimWorld
from clients.sim.camera import orbit_angles
from clients.sim.grading import GradingConfig, grade_claim, observable_state
from clients.sim.nuisance import NuisanceConfig, sample_nuisance
from clients.sim.renderer import Renderer
from clients.sim.scenarios import Scenario
from clients.sim.state import AssemblyState, Nuisance, Placement

__all__ = [
    "SessionConfig",
    "SessionSummary",
    "UnknownScenarioError",
    "export_session",
    "render_session",
    "session_nuisance",
]

_INTENT_REASON = {"confirm": "confirmation", "correct": "correction"}


@dataclass(frozen=True)
class SessionConfig:
    fps: float = 10.0
    width: int = 480  # ~70 ms a frame with shadows on two cores; 640x480 costs ~110 ms
    height: int = 360
    seed: int = 0
    fov_deg: float = 45.0
    jpeg_quality: int = 90
    audio_dir: Path = AUDIO_DIR
    grading: GradingConfig = field(default_factory=GradingConfig)

    def __post_init__(self) -> None:
        if not 0.5 <= self.fps <= 60.0:
            raise ValueError("fps must lie in [0.5, 60]")
        if not 5.0 < self.fov_deg < 150.0:
            raise ValueError("fov_deg must lie in (5, 150)")


@dataclass(frozen=True)
class SessionSummary:
    out: Path
    frames: int
    duration_s: float
    annotations: int
    audio: bool
    missing_audio: tuple[str, ...]


def session_nuisance(world: SimWorld, scenario: Scenario, seed: int) -> Nuisance:
    """One nuisance for the whole session: lighting, shade, distractors and free gear spin only."""
    rng = np.random.default_rng([seed, 7])
    everyone = AssemblyState(parts={p: world.states(p)[0] for p in world.part_ids})
    nz = sample_nuisance(world, everyone, rng, NuisanceConfig(workpiece_xy_m=0.0, workpiece_yaw_deg=0.0))
    spin = {
        p: Placement(rpy_deg=(0.0, 0.0, j.rpy_deg[2]))
        for p, j in nz.part_jitter.items()
        if any(s.spin for s in world.spec.parts[p].states.values())
    }
    # distractors must stay clear of every table spot a part of the scenario may use
    return nz.model_copy(update={"part_jitter": spin, "workpiece_jitter": Placement()})


def _reason(cur: FrameSpec, prev: FrameSpec | None) -> str:
    if prev is None:
        return "initial"
    if cur.state.parts != prev.state.parts or cur.carrying or prev.carrying:
        return "state_change"
    if cur.state.workpiece != prev.state.workpiece:
        return "object_reorientation"
    if cur.hand_passes or prev.hand_passes:
        return "occlusion"
    if cur.motion == "approach":
        return "zoom"
    return "camera_motion"


def export_session(
    world: SimWorld,
    scenario: Scenario,
    out: Path,
    cfg: SessionConfig = SessionConfig(),
    progress: Callable[[int], None] | None = None,
) -> SessionSummary:
    """Render a scenario into ``out / scenario.name``; returns what was written."""
    root = Path(out) / scenario.name
    (root / "frames").mkdir(parents=True, exist_ok=True)
    manifest = load_manifest(cfg.audio_dir)
    timeline = Timeline(world, scenario, session_nuisance(world, scenario, cfg.seed), fov_deg=cfg.fov_deg)
    claims = [c for c in world.kb.step_claims() if c in world.spec.claims]
    n_frames = max(1, round(timeline.duration_s * cfg.fps))
    frames: list[dict] = []
    annotations: list[dict] = []
    truth_lines: list[str] = []
    observed: dict[str, str] = {}
    decided: dict[str, str] = {}
    truths: list[dict[str, str]] = []
    prev: FrameSpec | None = None
    intrinsics = None
    with Renderer(world, cfg.width, cfg.height) as renderer:
        for i in range(n_frames):
            t = i / cfg.fps
            fs = timeline.frame(t)
            res = renderer.render(fs.state, fs.camera, fs.nuisance, claims=claims)
            intrinsics = res.intrinsics
            name = f"frames/{i:06d}.jpg"
            cv2.imwrite(str(root / name), res.rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, cfg.jpeg_quality])
            inv = np.linalg.inv(res.layout.workpiece)
            az, el, dist = orbit_angles(fs.camera.eye, res.layout.look_at_world(world.spec.look_at), inv)
            frames.append({"index": i, "t_s": round(t, 4), "file": name, "pose": res.pose.model_dump(),
                           "azimuth_deg": round(az, 3), "elevation_deg": round(el, 3),
                           "distance_m": round(dist, 4)})  # fmt: skip
            reason = _reason(fs, prev)
            claim_rows = {}
            truth_now: dict[str, str] = {}
            for c in claims:
                graded = grade_claim(world.kb.claim(c), res.role_visibility[c], cfg.grading)
                truth = "supported" if world.claim_holds(c, fs.state.parts) else "contradicted"
                obs = observable_state(graded, truth, world.refuting_clauses(c, fs.state.parts))
                truth_now[c] = truth
                claim_rows[c] = {"truth": truth, "grade": graded.grade, "state": obs}
                if observed.get(c) != obs:
                    # a claim that becomes decidable with a different truth than when it was last
                    # decided changed state while unobserved: that is a state change, not a reveal
                    why = reason
                    if obs != "insufficient" and decided.get(c, truth) != truth:
                        why = "state_change"
                    annotations.append({"t": round(t, 4), "claim": c, "state": obs, "reason": why,
                                        "truth": truth, "frame": i})  # fmt: skip
                    observed[c] = obs
                if obs != "insufficient":
                    decided[c] = truth
            truths.append(truth_now)
            truth_lines.append(json.dumps({
                "index": i, "t_s": round(t, 4), "parts": fs.state.parts,
                "role_visibility": {c: {r: round(v, 4) for r, v in rv.items()} for c, rv in res.role_visibility.items()},
                "boxes": {k: list(v) for k, v in res.boxes.items() if k != "fixture"},
                "motion": fs.motion, "claims": claim_rows,
                "workpiece": fs.state.workpiece.model_dump(), "carrying": list(fs.carrying),
                "hand_passes": list(fs.hand_passes),
            }))  # fmt: skip
            prev = fs
            if progress:
                progress(1)
    dialogue, missing, clips = _dialogue(world, scenario, manifest, cfg)
    for say, entry in zip(scenario.dialogue, dialogue, strict=True):
        reason = _INTENT_REASON.get(entry["expect_intent"] or "")
        claim = say.claim or _claim_of(world, claims, entry.get("slots") or {})
        if reason is None or claim is None:
            continue
        k = min(len(truths) - 1, max(0, round(say.t_s * cfg.fps)))
        annotations.append({"t": say.t_s, "claim": claim, "state": truths[k][claim], "reason": reason,
                            "truth": truths[k][claim], "frame": k, "utterance_id": say.utterance})  # fmt: skip
    annotations.sort(key=lambda a: (a["t"], a["claim"]))
    has_audio = manifest is not None
    if has_audio:
        write_wav(root / "audio.wav", mix_track(timeline.duration_s, clips), SAMPLE_RATE)
    assert intrinsics is not None
    session = {
        "name": scenario.name, "task": world.kb.task, "world": world.name, "seed": cfg.seed, "fps": cfg.fps,
        "width": cfg.width, "height": cfg.height, "duration_s": round(timeline.duration_s, 4),
        "description": scenario.description, "intrinsics": intrinsics.model_dump(),
        "audio": "audio.wav" if has_audio else None, "audio_rate": SAMPLE_RATE, "missing_audio": missing,
        "frames": frames,
        "dialogue": [{k: v for k, v in d.items() if k != "slots"} for d in dialogue],
    }  # fmt: skip
    (root / "session.json").write_text(json.dumps(session, indent=1))
    (root / "truth.jsonl").write_text("".join(line + "\n" for line in truth_lines))
    (root / "annotations.jsonl").write_text("".join(json.dumps(a) + "\n" for a in annotations))
    return SessionSummary(out=root, frames=n_frames, duration_s=timeline.duration_s, annotations=len(annotations),
                          audio=has_audio, missing_audio=tuple(missing))  # fmt: skip


def _dialogue(
    world: SimWorld, scenario: Scenario, manifest: dict[str, Utterance] | None, cfg: SessionConfig
) -> tuple[list[dict], list[str], list[tuple[float, np.ndarray]]]:
    entries: list[dict] = []
    missing: list[str] = []
    clips: list[tuple[float, np.ndarray]] = []
    for say in scenario.dialogue:
        utt = manifest.get(say.utterance) if manifest is not None else None
        if utt is None:
            missing.append(say.utterance)
            entries.append({"t_s": say.t_s, "utterance_id": say.utterance, "text": None, "wav": None,
                            "expect_intent": None, "claim": say.claim, "slots": {}})  # fmt: skip
            continue
        entries.append({"t_s": say.t_s, "utterance_id": say.utterance, "text": utt.text, "wav": utt.file,
                        "expect_intent": utt.intent, "claim": say.claim, "duration_s": utt.duration_s,
                        "slots": utt.slots})  # fmt: skip
        clips.append((say.t_s, read_wav(cfg.audio_dir / utt.file)))
    return entries, missing, clips


def _claim_of(world: SimWorld, claims: list[str], slots: dict[str, str]) -> str | None:
    part = slots.get("part")
    for c in claims:
        if part is not None and world.claim_part(c) == part:
            return c
    return None


class UnknownScenarioError(ValueError):
    """A session name that is neither a named scenario of the world nor a random one."""


def render_session(
    name: str,
    out: Path,
    seed: int = 0,
    *,
    world: SimWorld | None = None,
    random: bool = False,
    duration_s: float = 24.0,
    config: SessionConfig | None = None,
    progress: Callable[[int], None] | None = None,
) -> SessionSummary:
    """Render a named scenario (or, with ``random`` or a name starting ``random``, a random one).

    The result lands in ``out / name``. Named scenarios come from ``worlds/<world>_sessions.yaml``.
    """
    from clients.sim._world import load_world
    from clients.sim.scenarios import load_scenarios, random_scenario

    world = world or load_world()
    cfg = config or SessionConfig(seed=seed)
    if cfg.seed != seed:
        cfg = replace(cfg, seed=seed)
    if random or name.startswith("random"):
        scenario = random_scenario(world, seed, duration_s=duration_s, name=name)
    else:
        scenarios = load_scenarios(world)
        if name not in scenarios:
            known = ", ".join(sorted(scenarios)) or "none"
            raise UnknownScenarioError(
                f"unknown session {name!r} (named sessions: {known}; a name starting with 'random' draws one)"
            )
        scenario = scenarios[name]
    return export_session(world, scenario, out, cfg, progress=progress)


def ensure_session(name: str, out: Path, seed: int = 0) -> Path:
    """The folder ``out / name`` of a rendered session, rendering it first if it is not there."""
    folder = Path(out) / name
    if not (folder / "session.json").exists():
        render_session(name, Path(out), seed=seed)
    return folder
