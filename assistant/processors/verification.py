"""Evidence to verdicts: one frame's evidence through the reasoning engine, and what follows.

For each analysed frame: the engine proposes steps and verifies the active claims (Eq.
proposal_to_claim, the verifier's decision rule); a ``step.proposal`` event goes out when the
current step or the active claims change; every active claim gets a verdict record
(supervision), a ``claim.state`` event when its shown state changes, and a chance to become a
deficit; visual resolutions are written as they arise; proactive responses (guidance, warnings,
confirmation requests) go to the operator.
"""

from __future__ import annotations

import time

from assistant.processors.claims import ClaimBoard
from assistant.processors.deficits import DeficitProcessor
from assistant.processors.ports import EventSink, SessionMetrics, TraceSink
from assistant.processors.responses import ResponseSender
from assistant.processors.supervision import SupervisionRecorder
from assistant.reasoning.engine import FrameUpdate, ReasoningEngine
from protocols import Evidence, StepProbability, StepProposalEvent, Topic

__all__ = ["VerificationProcessor"]


class VerificationProcessor:
    def __init__(
        self,
        engine: ReasoningEngine,
        board: ClaimBoard,
        recorder: SupervisionRecorder,
        deficits: DeficitProcessor,
        responses: ResponseSender,
        events: EventSink,
        trace: TraceSink,
        metrics: SessionMetrics,
    ) -> None:
        self.engine = engine
        self.board = board
        self.recorder = recorder
        self.deficits = deficits
        self.responses = responses
        self.events = events
        self.trace = trace
        self.metrics = metrics
        self._last: tuple[str | None, tuple[str, ...]] | None = None

    async def process_evidence(self, evidence: Evidence, arrived_mono: float | None = None) -> FrameUpdate:
        """Run one frame's evidence z_t through the engine and publish what changed."""
        shown_before = dict(self.board.shown)
        update = self.engine.on_evidence(evidence)
        await self._proposal(update, evidence.t_ns)
        self.recorder.record_verdicts(evidence, update.verdicts, self.engine.scores, shown_before)
        self.recorder.drain()  # resolutions by the verifier (no labels come from a frame)
        for claim, verdict in update.verdicts.items():
            if await self.board.show(claim, verdict, evidence.t_ns) and arrived_mono is not None:
                self.metrics.claim_shown((time.monotonic() - arrived_mono) * 1000)
            await self.deficits.process_claim(claim, verdict, "timeout")
        for response in update.responses:
            await self.responses.send(response)  # proactive: no query to time
        return update

    async def _proposal(self, update: FrameUpdate, t_ns: int) -> None:
        proposal = update.proposal
        if not proposal.settled:  # the proposal hysteresis has not shown a step yet
            return
        step = proposal.steps[0] if proposal.steps else None
        key = (step, tuple(proposal.active_claims))
        if key == self._last:
            return
        self._last = key
        event = await self.events.emit(
            StepProposalEvent,
            t_ns=t_ns,
            step=step,
            top_k=[StepProbability(step=s, p=float(proposal.probabilities[s])) for s in proposal.steps],
            active_claims=list(proposal.active_claims),
            expert_weights={k: float(v) for k, v in proposal.expert_weights.items()},
        )
        self.trace.record(Topic.REASONING_PROPOSAL, event, t_ns)
