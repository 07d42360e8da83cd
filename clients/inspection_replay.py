"""Glue for ``evaluate inspection``: lattice runs as replay setups, and the live path on one image.

``setups_from_lattice`` reads a rendered lattice directory (``lattice.json`` + JPEGs, as written by
``clients.sim.lattice.run_lattice``) into :class:`~inspection.evaluate.LatticeSetup` objects whose
images and grades sit behind :class:`~inspection.evaluate.HiddenViews`. ``LivePathAnalyzer`` is the
same perception -> evidence -> verifier -> deficit path a live session runs: the shipped detector
(stateless, one image), :func:`assistant.reasoning.verifier.verify_claim` at the robot-evaluation
operating point and :func:`assistant.deficits.build_deficit`. Choice: a one-shot replay has no
dwell time, so an insufficient verdict raises its deficit at once; the setups' earlier steps are
complete, so prerequisites count as verified (the history a live session would hold).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import cv2
import numpy as np

from clients.sim.lattice import depth_path
from inspection.evaluate import Analysis, HiddenViews, LatticeSetup, ViewObservation
from kb import TaskKB
from protocols import CameraGeometry, CameraIntrinsics, ClaimVerdict, LatticeSpec, LatticeViewSpec, Pose
from protocols.geometry import decode_depth

__all__ = ["LivePathAnalyzer", "setups_from_lattice"]


def _read_depth(path: Path) -> np.ndarray | None:
    """A lattice view's depth map (uint16 mm PNG) in metres; None when the run saved none."""
    if not path.is_file():
        return None
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    return None if raw is None or raw.ndim != 2 else decode_depth(raw)


def setups_from_lattice(root: Path, evaluated_only: bool = True) -> tuple[LatticeSpec, list[LatticeSetup]]:
    doc = json.loads((root / "lattice.json").read_text(encoding="utf-8"))
    views = doc["views"]
    lattice = LatticeSpec(
        views=[
            LatticeViewSpec(
                id=v["id"], yaw_deg=v["yaw_deg"], elevation_deg=v["elevation_deg"], pose=Pose(**v["pose"])
            )
            for v in views
        ],
        radius_m=views[0]["distance_m"],
        intrinsics=CameraIntrinsics(**views[0]["intrinsics"]),
    )
    setups = []
    for s in doc["setups"]:
        if evaluated_only and not s["evaluated"]:
            continue
        obs = []
        for v, sv in zip(views, s["views"], strict=True):
            cam = CameraGeometry(
                source="known",
                pose=Pose(**v["pose"]),
                intrinsics=CameraIntrinsics(**v["intrinsics"]),
                azimuth_deg=sv["object_azimuth_deg"],
                elevation_deg=sv["object_elevation_deg"],
                distance_m=sv["object_distance_m"],
                quality=1.0,
            )
            obs.append(ViewObservation(image=(root / sv["image"]).read_bytes(), camera=cam,
                                       depth=_read_depth(root / depth_path(sv["image"]))))  # fmt: skip
        setups.append(
            LatticeSetup(
                id=s["id"], claim=s["claim"], outcome=s["outcome"],
                views=HiddenViews(obs, [sv["grade"] for sv in s["views"]]),
            )
        )  # fmt: skip
    return lattice, setups


class LivePathAnalyzer:
    """Perception -> evidence -> shared verifier -> deficit on one image (what a live session does)."""

    def __init__(self, kb: TaskKB) -> None:
        from assistant.config import VisionSettings
        from assistant.reasoning.config import VerifierConfig
        from assistant.vision import FrameAnalyzer

        self.kb = kb
        self.analyzer = FrameAnalyzer.build(kb, VisionSettings())
        self.verifier_config = VerifierConfig.robot_evaluation()
        self.latency_ms: list[float] = []

    def __call__(self, image: bytes, camera: CameraGeometry, claim: str) -> Analysis:
        from assistant.deficits import build_deficit
        from assistant.reasoning.verifier import verify_claim

        t0 = time.perf_counter()
        c = self.kb.claim(claim)
        wanted = [c.id, *(cf.claim for cf in c.counterfactuals if cf.claim)]
        evidence = self.analyzer.analyze_once(image, time.time_ns(), camera, wanted)
        verdict = verify_claim(
            self.kb, claim, evidence, prerequisites_verified=True, config=self.verifier_config
        )
        state = verdict.state.value
        self.latency_ms.append((time.perf_counter() - t0) * 1000)
        if state != "insufficient":
            return Analysis(state=state, deficit=None)
        summary = ClaimVerdict(
            claim=claim,
            state=state,
            g_plus=float(verdict.g_plus),
            g_minus=float(verdict.g_minus),
            margin=float(max(-1.0, min(1.0, verdict.margin))),
            missing_roles={k: float(v) for k, v in verdict.missing_roles.items()},
            admissible=verdict.admissible,
        )
        step = self.kb.step_of_claim(claim)
        deficit = build_deficit(
            self.kb, session="lattice-replay", verdict=summary, evidence=evidence,
            step=step.id if step else None, reason="timeout", prerequisites_verified=True,
            created_ns=time.time_ns(),
        )  # fmt: skip
        return Analysis(state=state, deficit=deficit)
