"""The reasoning core (DESIGN.md §6): step proposal, claim verification, memory and responses.

Pure logic over the evidence object z_t (``protocols.Evidence``) and a task KB; no I/O. One
:class:`ReasoningEngine` per session holds proposal + verifier + memory + responder; the live service
and the annotation replay drive the same object. The verification evaluation harness lives in
``assistant.reasoning.evaluation`` (numpy only, imported on demand).
"""

from assistant.reasoning.config import (
    GateConfig,
    ProposalConfig,
    ReasoningConfig,
    ResponderConfig,
    VerifierConfig,
)
from assistant.reasoning.engine import EngineSnapshot, FrameUpdate, ReasoningEngine, UnknownClaimError
from assistant.reasoning.gate import CONTEXT_FEATURES, EXPERTS, ContextGate, GateRecord
from assistant.reasoning.identification import HeldGuess, guess_held_part
from assistant.reasoning.memory import (
    ClaimChange,
    ClaimRecord,
    Memory,
    Resolution,
    StepCompletion,
    ValidityLabel,
)
from assistant.reasoning.proposal import EmbeddingIndex, Proposal, StepProposer, expand_steps
from assistant.reasoning.responder import IntentLike, Phraser, Responder, Response, ResponseKind, SessionView
from assistant.reasoning.scoring import ClaimScorer, missing_role_weight
from assistant.reasoning.states import ClaimScores, ClaimState, EvidenceSnapshot, Verdict, VerdictReason
from assistant.reasoning.temporal import PosteriorFilter, ScoreSmoother, decide_posterior, posterior
from assistant.reasoning.verifier import Verifier, prerequisite_claims, verify_claim

__all__ = [
    "CONTEXT_FEATURES",
    "EXPERTS",
    "ClaimChange",
    "ClaimRecord",
    "ClaimScorer",
    "ClaimScores",
    "ClaimState",
    "ContextGate",
    "EmbeddingIndex",
    "EngineSnapshot",
    "EvidenceSnapshot",
    "FrameUpdate",
    "GateConfig",
    "GateRecord",
    "HeldGuess",
    "IntentLike",
    "Memory",
    "Phraser",
    "PosteriorFilter",
    "Proposal",
    "ProposalConfig",
    "ReasoningConfig",
    "ReasoningEngine",
    "Resolution",
    "Responder",
    "ResponderConfig",
    "Response",
    "ResponseKind",
    "ScoreSmoother",
    "SessionView",
    "StepCompletion",
    "StepProposer",
    "UnknownClaimError",
    "ValidityLabel",
    "Verdict",
    "VerdictReason",
    "Verifier",
    "VerifierConfig",
    "decide_posterior",
    "expand_steps",
    "guess_held_part",
    "missing_role_weight",
    "posterior",
    "prerequisite_claims",
    "verify_claim",
]
