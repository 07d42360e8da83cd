"""Perception: detector inference, tracking, geometry, scene-graph relations and role scores,
assembled into the evidence object z_t (DESIGN.md §6; paper: Egocentric Assistant, PI-TwinSwap)."""

from assistant.perception._errors import PerceptionError
from assistant.perception._quantize import int8_graph_path, int8_graph_problem, quantize_detector
from assistant.perception.detector import DEFAULT_WEIGHTS, Detector, DetectorConfig, RawDetections
from assistant.perception.evidence import PerceptionConfig, PerceptionPipeline, layout_embedding
from assistant.perception.geometry import (
    ArucoMarker,
    ArucoPoseProvider,
    DepthProvider,
    GeometryProvider,
    KnownPoseProvider,
    ObjectFrame,
    object_angles,
)
from assistant.perception.metrics import DetectorMetrics, FrameResult, GroundTruth, box_iou, evaluate_frames
from assistant.perception.roles import TARGET_FULL, Absence, claim_role_evidence, part_family
from assistant.perception.scene_graph import PREDICATES, relation_scores, scene_relations
from assistant.perception.tracking import Tracker, TrackerConfig

__all__ = [
    "DEFAULT_WEIGHTS",
    "PREDICATES",
    "TARGET_FULL",
    "Absence",
    "ArucoMarker",
    "ArucoPoseProvider",
    "DepthProvider",
    "Detector",
    "DetectorConfig",
    "DetectorMetrics",
    "FrameResult",
    "GeometryProvider",
    "GroundTruth",
    "KnownPoseProvider",
    "ObjectFrame",
    "PerceptionConfig",
    "PerceptionError",
    "PerceptionPipeline",
    "RawDetections",
    "Tracker",
    "TrackerConfig",
    "box_iou",
    "claim_role_evidence",
    "evaluate_frames",
    "int8_graph_path",
    "int8_graph_problem",
    "layout_embedding",
    "object_angles",
    "part_family",
    "quantize_detector",
    "relation_scores",
    "scene_relations",
]
