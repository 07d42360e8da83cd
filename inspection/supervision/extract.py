"""Per-trace extraction: resolution records -> gated, weighted role records (the map step of learning).

For each resolution record e^r of a trace (``records.resolution_records``):

1. the observation change Delta o is the trace's frames from ``window_s`` (3 s) before the resolving
   frame - but not before the claim went insufficient - up to it (at most ``max_frames`` (12),
   evenly subsampled, tracked at most ``track_max_side`` (360) px large: the flow thresholds are
   rescaled to 720 px, the calibration gets full-size pixels); the evidence at the window's first
   frame is z, the resolving evidence z';
2. keypoints are tracked through those frames (for the calibration) and the motion source is
   classified frame to frame with re-seeded keypoints (``motion.classify_motion_steps``: over a long
   orbit the first frame's peripheral keypoints leave the view, which read as unknown or
   object-relative motion);
3. the camera displacement comes from the object-centred calibration with the traced camera poses
   (``inspection.policy.calibration``); without poses or intrinsics, from the service-reported
   object-centred angles of z and z' (quality 0: a mismatched reference type for the kernel);
4. the transfer gate (``transfer``) gives the outcome, reason, token and T_i; ``state_change`` when
   the claim resolved to a different state than it last showed (settled) before going insufficient,
   ``unknown`` when it never showed one (choice: a first decision may follow an assembly change);
5. each revealed role q yields one ``PolicyRecord`` with I_i = R_0(c, q) (0.5 for a role the prior
   does not list: "lower importance for role fallback"), g_i = clip_[0.05,1](e'_q - e_q),
   w^pi = T rho S I g, w^R, and the geometric target y^g = sign(De) max(|De| - 0.05, 0) with E the
   role score e_tq (choice: the frozen scorer's score of the revealed role) and weight
   T rho S I / (records of the transition).

The counterfactual family f of a record is the claim's KB counterfactual family whose role gate
chi(f, q) is largest for q (``generic`` when the claim lists none).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import cv2
import numpy as np

from kb import TaskKB
from protocols import CameraIntrinsics, CameraPose, EvidenceSnapshotRecord, PolicyRecord, ResolutionRecord

from ..policy.calibration import object_centred_displacement
from ..policy.requirements import normalised_prior
from .motion import MotionEstimate, MotionSettings, classify_motion_steps, decode_gray, track_keypoints
from .records import RecordSettings, SessionTrace, claim_frame_states, resolution_records, validity_records
from .transfer import GateSettings, gain_factor, motion_weight, requirement_weight, transfer_gate

__all__ = ["ExtractSettings", "TraceExtraction", "extract_records"]


@dataclass(frozen=True)
class ExtractSettings:
    window_s: float = 3.0
    max_frames: int = 12
    track_max_side: int = 360  # frames are tracked at most this large (flow thresholds rescale)
    deadband: float = 0.05  # y^g dead band
    records: RecordSettings = field(default_factory=RecordSettings)
    motion: MotionSettings = field(default_factory=MotionSettings)
    gate: GateSettings = field(default_factory=GateSettings)


@dataclass
class TraceExtraction:
    session: str
    records: list[PolicyRecord] = field(default_factory=list)
    transitions: list[dict] = field(default_factory=list)  # one row per e^r: times, gate reason, token
    validity: int = 0
    counts: Counter = field(default_factory=Counter)


def _family(kb: TaskKB, claim: str, role: str) -> str:
    fams = [cf.family for cf in kb.claim(claim).counterfactuals]
    if not fams:
        return "generic"
    return max(fams, key=lambda f: (kb.counterfactual_families.get(f, {}).get(role, 0.0), -fams.index(f)))


def _intrinsics(trace: SessionTrace) -> CameraIntrinsics | None:
    if trace.info is not None and trace.info.intrinsics is not None:
        return trace.info.intrinsics
    for ev in trace.evidence:
        if ev.geometry.intrinsics is not None:
            return ev.geometry.intrinsics
    return None


def _nearest_pose(poses: list[CameraPose], t_ns: int, tol_ns: int = 60_000_000) -> CameraPose | None:
    if not poses:
        return None
    ts = np.fromiter((p.t_ns for p in poses), dtype=np.int64, count=len(poses))
    i = int(np.searchsorted(ts, t_ns))
    best = min((j for j in (i - 1, i) if 0 <= j < len(poses)), key=lambda j: abs(int(ts[j]) - t_ns))
    return poses[best] if abs(int(ts[best]) - t_ns) <= tol_ns else None


def _last_decided_before(
    frames: list[tuple[str, EvidenceSnapshotRecord]], t_ns: int, settle: int
) -> str | None:
    """The last state held for ``settle`` frames in a row before ``t_ns`` (None if none was)."""
    last, run_state, run = None, "", 0
    for state, snap in frames:
        if snap.t_ns >= t_ns:
            break
        run = run + 1 if state == run_state else 1
        run_state = state
        if state != "insufficient" and run >= settle:
            last = state
    return last


def _window_start(res: ResolutionRecord, cfg: ExtractSettings) -> int:
    assert res.after is not None
    start = res.after.t_ns - int(cfg.window_s * 1e9)
    if res.insufficient_since_ns is not None:
        start = max(start, res.insufficient_since_ns)
    return start


def extract_records(
    trace: SessionTrace, kb: TaskKB, cfg: ExtractSettings = ExtractSettings()
) -> TraceExtraction:
    """Gated, weighted role records of one trace (module docstring)."""
    out = TraceExtraction(session=trace.session)
    out.validity = len(validity_records(trace, kb))
    r0 = normalised_prior(kb)
    states = claim_frame_states(trace, kb, cfg.records)
    intr = _intrinsics(trace)
    cache: dict[tuple[int, int], tuple[MotionEstimate | None, object]] = {}  # one track per window
    image_ts = np.fromiter((im.t_ns for im in trace.images), dtype=np.int64, count=len(trace.images))
    for res in resolution_records(trace, kb, cfg.records, states):
        if res.after is None or not res.revealed_roles:
            continue
        t0, t1 = _window_start(res, cfg), res.after.t_ns
        lo, hi = int(np.searchsorted(image_ts, t0)), int(np.searchsorted(image_ts, t1, side="right"))
        idx = list(range(lo, hi))
        if len(idx) > cfg.max_frames:
            idx = sorted({idx[round(k)] for k in np.linspace(0, len(idx) - 1, cfg.max_frames)})
        frames = [trace.images[i] for i in idx]
        before = _snapshot_at(states.get(res.claim, []), frames[0].t_ns if frames else t0) or res.before
        motion, disp = cache.get((t0, t1), (None, None))
        if motion is None and len(frames) >= 2:
            grays = [decode_gray(f.data) for f in frames]
            factor = min(1.0, cfg.track_max_side / max(grays[0].shape))
            if factor < 1.0:
                size = (round(grays[0].shape[1] * factor), round(grays[0].shape[0] * factor))
                grays = [cv2.resize(g, size, interpolation=cv2.INTER_AREA) for g in grays]
            tracks = track_keypoints(grays, cfg.motion)
            motion = classify_motion_steps(grays, cfg.motion)
            poses = [_nearest_pose(trace.poses, f.t_ns) for f in frames]
            if intr is not None and all(p is not None for p in poses):
                disp = object_centred_displacement(tracks.points / factor, tracks.alive, tracks.cycle_error_px,
                                                   [p.pose for p in poses], intr, tracks.retention)  # type: ignore[union-attr]  # fmt: skip
            cache[(t0, t1)] = (motion, disp)
        motion = motion or MotionEstimate("unknown", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        if disp is not None:
            daz, delv, quality = disp.d_azimuth_rad, disp.d_elevation_rad, disp.quality
        elif before is not None and before.azimuth_deg is not None and res.after.azimuth_deg is not None:
            daz = math.radians(((res.after.azimuth_deg - before.azimuth_deg + 180) % 360) - 180)
            delv = math.radians((res.after.elevation_deg or 0.0) - (before.elevation_deg or 0.0))
            quality = 0.0
        else:
            daz = delv = None
            quality = 0.0
        previous = _last_decided_before(
            states.get(res.claim, []), res.insufficient_since_ns or t0, cfg.records.settle_frames
        )
        state_changed = previous is not None and previous != res.resolved_to
        if previous is None:  # never decided before: whether the assembly changed is unknown
            motion = MotionEstimate("unknown", motion.central_px, motion.peripheral_px, motion.cosine,
                                    motion.log_scale, motion.retention, motion.rho)  # fmt: skip
        occ_drop = (before.occlusion or 0.0) - (res.after.occlusion or 0.0) if before is not None else 0.0
        gate = transfer_gate(
            motion, None if daz is None else math.degrees(daz), None if delv is None else math.degrees(delv),
            state_changed=state_changed, occlusion_drop=occ_drop, occlusion_after=res.after.occlusion or 0.0,
            cfg=cfg.gate,
        )  # fmt: skip
        episode = f"{trace.session}:{res.claim}:{res.after.t_ns}"
        out.transitions.append({
            "episode": episode, "claim": res.claim, "t_before_ns": t0, "t_after_ns": t1,
            "since_ns": res.insufficient_since_ns, "outcome": gate.outcome, "reason": gate.reason,
            "token": gate.token, "motion": motion.source, "central_px": round(motion.central_px, 2),
            "peripheral_px": round(motion.peripheral_px, 2), "cosine": round(motion.cosine, 3),
            "roles": list(res.revealed_roles), "frames": len(frames), "retention": round(motion.retention, 3),
            "d_azimuth_deg": None if daz is None else round(math.degrees(daz), 1),
            "d_elevation_deg": None if delv is None else round(math.degrees(delv), 1),
            "previous": previous, "resolved_to": res.resolved_to, "occlusion_drop": round(occ_drop, 3),
            "occlusion_after": round(res.after.occlusion or 0.0, 3),
        })  # fmt: skip
        n = len(res.revealed_roles)
        for role in res.revealed_roles:
            importance = r0.get(res.claim, {}).get(role, 0.0) or 0.5
            d_e = res.after.role_scores.get(role, 0.0) - (
                before.role_scores.get(role, 0.0) if before else 0.0
            )
            g = gain_factor(d_e)
            rho = motion.rho
            y_g = math.copysign(max(abs(d_e) - cfg.deadband, 0.0), d_e)
            out.records.append(PolicyRecord(
                session=trace.session, episode=episode, claim=res.claim, role=role,
                family=_family(kb, res.claim, role), outcome=gate.outcome, reason=gate.reason,
                token=gate.token, action_family=gate.action_family, transfer=gate.transfer,
                transfer_as_camera=gate.transfer_as_camera, rho=rho, importance=importance, gain=g,
                w_pi=motion_weight(gate.transfer, rho, importance, g),
                w_pi_as_camera=motion_weight(gate.transfer_as_camera, rho, importance, g),
                w_r=requirement_weight(res.rho, importance, n, gate.reason == "state_change"),
                d_azimuth_rad=daz, d_elevation_rad=delv, quality=quality, signed_gain=y_g,
                geo_weight=gate.transfer * rho * importance / n,
                geo_weight_as_camera=gate.transfer_as_camera * rho * importance / n,
            ))  # fmt: skip
            out.counts["kept" if gate.outcome != "rejected" else f"rejected:{gate.reason}"] += 1
    return out


def _snapshot_at(
    frames: list[tuple[str, EvidenceSnapshotRecord]], t_ns: int
) -> EvidenceSnapshotRecord | None:
    best = None
    for _, snap in frames:
        if snap.t_ns <= t_ns:
            best = snap
        else:
            break
    return best if best is not None else (frames[0][1] if frames else None)
