"""Grounded response generation: deterministic templates over the KB, memory and the verdicts.

The responder never overrides verification: every sentence that says a claim holds or a step is done
is produced by :func:`Wording.affirm` / :func:`Wording.step_done`, which refuse claims and steps that
memory does not hold as supported, and every response lists the claims it affirms in ``asserted``
(always a subset of the supported claims, tested). Missing evidence is explained with the KB's
``role_descriptions``, counterfactuals with their KB descriptions or the counterfactual claim's part.

Response kinds follow the wire protocol (answer | guidance | confirm_request | warning); a question
back to the operator ("did you mean ...?") is an ``answer`` with ``clarify=True``.

An optional :class:`Phraser` (e.g. a small LLM) may rephrase a response; it receives the template
text and the facts, and its output replaces the text only when it returns a non-empty string without
raising. Kinds, grounding and ``asserted`` never change, and offline the templates are used.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from assistant.reasoning.config import ResponderConfig
from assistant.reasoning.identification import guess_held_part
from assistant.reasoning.responses import IntentLike, Phraser, Response, ResponseKind, SessionView
from assistant.reasoning.states import ClaimState, VerdictReason
from assistant.reasoning.wording import Wording
from kb import TaskKB

__all__ = ["IntentLike", "Phraser", "Responder", "Response", "ResponseKind", "SessionView"]


class Responder:
    def __init__(
        self, kb: TaskKB, config: ResponderConfig | None = None, phraser: Phraser | None = None
    ) -> None:
        self.kb = kb
        self.config = config or ResponderConfig()
        self.words = Wording(kb, self.config)
        self.phraser = phraser
        self._handlers = {
            "part_query": self._part_query,
            "where_part": self._where_part,
            "next_step": self._next_step,
            "current_step": self._current_step,
            "why_not": self._why_not,
            "history": self._history,
            "tools": self._tools,
            "safety": self._safety,
            "troubleshooting": self._troubleshooting,
            "claim_status": self._claim_status,
        }

    # -- entry points ------------------------------------------------------------------------------
    def respond(self, intent: IntentLike, view: SessionView) -> Response:
        handler = self._handlers.get(intent.name)
        if handler is None:
            return self._finish(self.unknown(), view)
        response = handler(intent, view)
        return self._finish(replace(response, intent=intent.name), view)

    def unknown(self) -> Response:
        return Response(
            "Sorry, I did not get that. You can ask which part you hold, where it goes, what to do next, "
            "why it is not moving on, what you have done, which tools you need, what to be careful about, "
            "or tell me about a problem.",
            "answer",
            intent="unknown",
            clarify=True,
        )

    def check_request(self, claim: str | None, view: SessionView) -> Response:
        """The operator asked for a (robot) check of a claim: say what will be checked and why."""
        if claim is None:
            return self.clarify("Which part should be checked?", (), "request_check")
        w = self.words
        if view.memory.state(claim) == ClaimState.SUPPORTED:
            text = f"That is already verified: {w.affirm(claim, view.memory)}."
            return self._finish(
                Response(text, "answer", "request_check", (claim,), (claim,), claim=claim), view
            )
        text = f"I will have it checked that {w.desc(claim)}."
        hint = w.missing_evidence(view.verdicts.get(claim))
        if hint:
            text += f" The check needs {hint}."
        return self._finish(Response(text, "answer", "request_check", (claim,), claim=claim), view)

    def clarify(self, text: str, options: tuple[str, ...] = (), intent: str | None = None) -> Response:
        return Response(text, "answer", intent=intent, clarify=True, options=options)

    def confirm_request(self, claim: str, view: SessionView) -> Response:
        w = self.words
        verdict = view.verdicts.get(claim)
        hint = w.missing_evidence(verdict)
        text = f"I can't confirm that {w.desc(claim)}. Is it?"
        if verdict is not None and verdict.reason == VerdictReason.MARGIN:
            text += " " + w.insufficient_reason(claim, verdict)  # it may be the look-alike
        elif hint:
            text += f" I need {hint}."
        return self._finish(Response(text, "confirm_request", grounded_on=(claim,), claim=claim), view)

    def all_done(self, view: SessionView, intent: str | None = None, *, thanks: bool = False) -> Response:
        """Every step is done (it asserts every step claim); ``thanks`` for a bare confirmation
        then, which has nothing left to label."""
        claims = tuple(self.kb.step_claims())
        text = self.words.all_done(view.memory)
        return Response(f"Thanks. {text}" if thanks else text, "answer", intent, claims, claims)

    def acknowledge(
        self, claim: str, state: ClaimState, view: SessionView, intent: str | None = None
    ) -> Response:
        """Answer to a confirmation or correction that memory has just applied."""
        w, memory = self.words, view.memory
        step = self.kb.step_of_claim(claim)
        if state == ClaimState.SUPPORTED and memory.state(claim) == ClaimState.SUPPORTED:
            text = f"Thanks, noted: {w.affirm(claim, memory)}."
            asserted = [claim]
            if step is not None and memory.step_complete(step.id):
                text += f" {w.step_done(step.id, memory)}."
                asserted.extend(c for c in step.claims if c not in asserted)
            text += " " + w.next_step_sentence(memory)
            resp = Response(text.strip(), "guidance", intent, tuple(asserted), tuple(asserted), claim=claim)
        else:
            text = f"Understood: it is not true yet that {w.desc(claim)}."
            if step is not None:
                text += f" {step.guidance}"
            text += " Tell me when it is fixed."
            resp = Response(text, "guidance", intent, (claim,), claim=claim)
        return self._finish(resp, view)

    def on_change(
        self, claim: str, before: ClaimState, after: ClaimState, view: SessionView
    ) -> Response | None:
        """Proactive guidance when the verifier changes a claim's state."""
        w, memory = self.words, view.memory
        step = self.kb.step_of_claim(claim)
        if after == ClaimState.SUPPORTED and memory.state(claim) == ClaimState.SUPPORTED:
            if step is None or not memory.step_complete(step.id):
                return self._finish(
                    Response(
                        f"{w.capital(w.affirm(claim, memory))}.",
                        "answer",
                        None,
                        (claim,),
                        (claim,),
                        claim=claim,
                    ),
                    view,
                )
            asserted = tuple(step.claims)
            text = (
                f"{w.step_done(step.id, memory)}: {w.affirm(claim, memory)}. {w.next_step_sentence(memory)}"
            )
            return self._finish(
                Response(text.strip(), "guidance", None, asserted, asserted, claim=claim), view
            )
        if after == ClaimState.CONTRADICTED:
            verdict = view.verdicts.get(claim)
            if verdict is not None and not verdict.admissible and verdict.blocking:
                pre = verdict.blocking[0]
                pre_step = self.kb.step_of_claim(pre)
                fix = f" {pre_step.name} first." if pre_step is not None else ""  # "Place the housing first."
                text = f"Hold on: it does not look like {w.desc(pre)}.{fix}"
                return self._finish(Response(text, "warning", None, (claim, pre), claim=claim), view)
            text = f"Check this: it does not look like {w.desc(claim)}{w.contradiction_detail(verdict)}."
            return self._finish(Response(text, "warning", None, (claim,), claim=claim), view)
        return None

    def robot_checked(
        self, claim: str, before: ClaimState, after: ClaimState, direction: str | None, view: SessionView
    ) -> Response | None:
        """A robot's re-verification changed the claim: say what it checked, from where, and what follows.

        "The robot checked the cover from the upper left: it is seated on the housing." The part and
        the claim come from the KB, the direction from the view the robot acquired
        (:meth:`Wording.view_direction`); without a part or a direction those parts are left out.
        """
        w, memory = self.words, view.memory
        if after not in (ClaimState.SUPPORTED, ClaimState.CONTRADICTED) or memory.state(claim) != after:
            return None
        part = self.kb.claim(claim).entities.get("part")
        what = f" the {w.part_name(part)}" if part is not None else ""
        where = f" from {direction}" if direction else ""
        lead = f"The robot checked{what}{where}"
        step = self.kb.step_of_claim(claim)
        if after == ClaimState.SUPPORTED:
            text = f"{lead}: {w.affirm_of_part(claim, memory)}."
            asserted: tuple[str, ...] = (claim,)
            if step is not None and memory.step_complete(step.id):
                text += f" {w.step_done(step.id, memory)}."
                asserted = tuple(dict.fromkeys((claim, *step.claims)))
            text += f" {w.next_step_sentence(memory)}"
            kind: ResponseKind = "guidance"
            return self._finish(Response(text.strip(), kind, None, asserted, asserted, claim=claim), view)
        text = f"{lead}: it does not look like {w.desc(claim)}."
        if step is not None:
            text += f" {step.guidance}"
        return self._finish(Response(text, "warning", None, (claim,), claim=claim), view)

    # -- intent handlers ---------------------------------------------------------------------------
    def _identify(self, view: SessionView, intent_name: str) -> tuple[str | None, Response | None, bool]:
        """Part id of the held part (``identification.py``; and whether it is only inferred from the
        step at hand: out of sight, no lift seen), or a hedged answer when identity is not clear
        enough or only a look-alike of the step's part is in view."""
        w, cfg = self.words, self.config
        guess = guess_held_part(self.kb, view)
        if guess is None:
            return None, self.clarify(
                "I can't see a part clearly. Hold it up in front of the camera.", (), intent_name
            ), False  # fmt: skip
        det = guess.part
        twins = tuple(self.kb.part(det.label).confusable_with)
        look = w.identity_cue()
        if guess.lookalike_in_view:
            options = (*twins, det.label)
            names = " or the ".join(w.part_name(p) for p in options)
            text = f"I see the {w.part_name(det.label)}, not the part in your hand: is it the {names}? I can't tell yet."
            if look:
                text += f" Show me {look}."
            return None, self.clarify(text, options, intent_name), False
        confident = det.confidence >= cfg.identity_confidence and det.identity_margin >= cfg.identity_margin
        if confident:
            return det.label, None, guess.inferred
        options = (det.label, *twins)
        names = " or the ".join(w.part_name(p) for p in options)
        text = (
            f"It is the {names}; I can't tell yet."
            if twins
            else f"It may be the {names}; I can't see it clearly yet."
        )
        if look:
            text += f" Show me {look}."
        return None, self.clarify(text, options, intent_name), guess.inferred

    def _part_query(self, intent: IntentLike, view: SessionView) -> Response:
        w = self.words
        part = intent.slots.part
        if part is None:
            part, hedge, unseen = self._identify(view, intent.name)
            if part is None:
                assert hedge is not None
                return hedge
            lead = (
                f"You are most likely holding the {w.part_name(part)} (it left my view a moment ago)"
                if unseen
                else f"It looks like the {w.part_name(part)}"
            )
        else:
            lead = f"That is the {w.part_name(part)}"
        p = self.kb.part(part)
        text = lead + (f": {p.description}." if p.description else ".")
        step = w.step_using(part)
        if step is not None:
            text += f" It is used in step {w.step_number(step)}, {self.kb.step(step).name.lower()}."
        else:
            text += " It is not used in this build."
        return Response(text, "answer")

    def _where_part(self, intent: IntentLike, view: SessionView) -> Response:
        w = self.words
        part = intent.slots.part
        if part is None:
            part, hedge, _ = self._identify(view, intent.name)
            if part is None:
                current = view.current_step()
                parts = self.kb.step(current).parts if current is not None else []
                if len(parts) != 1:
                    assert hedge is not None
                    return hedge
                part = parts[0]
        p = self.kb.part(part)
        step = w.step_using(part)
        if step is None:
            text = f"The {p.name} is not used in this build."
            if p.location:
                text += f" {w.capital(p.location)}."
            return Response(text, "answer")
        text = (
            f"The {p.name} goes {p.location}."
            if p.location
            else f"The {p.name} is for {self.kb.step(step).name.lower()}."
        )
        text += f" {self.kb.step(step).guidance}"
        return Response(text, "guidance")

    def _next_step(self, intent: IntentLike, view: SessionView) -> Response:
        w, memory = self.words, view.memory
        sid = memory.first_open_step()
        if sid is None:
            return self.all_done(view)
        step = self.kb.step(sid)
        pre_claims = tuple(c for p in step.preconditions for c in self.kb.step(p).claims)
        # a claim contradicted only because its part is not in place yet is the step itself, not a fix
        bad = [
            c
            for c in step.claims
            if memory.state(c) == ClaimState.CONTRADICTED and not view.not_placed_yet(c)
        ]
        text = f"Step {w.step_number(sid)} of {len(self.kb.steps)}: {step.name}. {step.guidance}"
        kind: ResponseKind = "guidance"
        if bad:
            text = f"First fix this: it does not look like {w.desc(bad[0])}. " + text
            kind = "warning"
        return Response(text, kind, grounded_on=pre_claims + tuple(step.claims))

    def _current_step(self, intent: IntentLike, view: SessionView) -> Response:
        w, memory = self.words, view.memory
        sid = view.current_step()
        if sid is None:
            return self.all_done(view)
        step = self.kb.step(sid)
        parts = [f"You are on step {w.step_number(sid)} of {len(self.kb.steps)}: {step.name}."]
        asserted: list[str] = []
        for cid in step.claims:
            state = memory.state(cid)
            if state == ClaimState.SUPPORTED:
                parts.append(f"{w.capital(w.affirm(cid, memory))}.")
                asserted.append(cid)
            elif state == ClaimState.CONTRADICTED:
                parts.append(f"Something is wrong: it does not look like {w.desc(cid)}.")
            else:
                parts.append(f"I can't confirm yet that {w.desc(cid)}.")
        return Response(" ".join(parts), "answer", grounded_on=tuple(step.claims), asserted=tuple(asserted))

    def _why_not(self, intent: IntentLike, view: SessionView) -> Response:
        w, memory = self.words, view.memory
        sid = intent.slots.step or view.current_step()
        if sid is None:
            return Response("Nothing is holding you up: every step is done.", "answer")
        step = self.kb.step(sid)
        reasons: list[str] = []
        grounded: list[str] = []
        warning = False
        for pre in step.preconditions:
            for cid in self.kb.step(pre).claims:
                state = memory.state(cid)
                if state == ClaimState.CONTRADICTED:
                    reasons.append(
                        f"{self.kb.step(pre).name} is not right: it does not look like {w.desc(cid)}."
                    )
                    grounded.append(cid)
                    warning = True
                elif state == ClaimState.INSUFFICIENT:
                    reasons.append(
                        f"{self.kb.step(pre).name} is not verified yet: I have not seen that {w.desc(cid)}."
                    )
                    grounded.append(cid)
        for cid in step.claims:
            state = memory.state(cid)
            if state == ClaimState.SUPPORTED:
                continue
            grounded.append(cid)
            verdict = view.verdicts.get(cid)
            if state == ClaimState.CONTRADICTED:
                warning = True
                if memory.record(cid).source == "correction":
                    reasons.append(f"You told me it is not true yet that {w.desc(cid)}.")
                elif verdict is None or verdict.admissible:
                    reasons.append(f"It does not look like {w.desc(cid)}{w.contradiction_detail(verdict)}.")
                continue
            reason = w.insufficient_reason(cid, verdict)
            if reason and reason not in reasons:
                reasons.append(reason)
        if not reasons:
            reasons.append(f"I am still checking {step.name.lower()}; keep it in view.")
        text = f"Step {w.step_number(sid)}, {step.name.lower()}: " + " ".join(reasons)
        return Response(text, "warning" if warning else "answer", grounded_on=tuple(dict.fromkeys(grounded)))

    def _claim_status(self, intent: IntentLike, view: SessionView) -> Response:
        """ "Is the cover seated?": what memory holds about the claim, never a label of it."""
        w, memory = self.words, view.memory
        claim = intent.slots.claim
        if claim is None:
            part = intent.slots.part
            if part is not None:
                return Response(f"The {w.part_name(part)} is not part of this build.", "answer")
            sid = view.current_step()
            claims = list(self.kb.step(sid).claims) if sid is not None else []
            if len(claims) != 1:
                options = tuple(p for c in claims if (p := self.kb.claim(c).entities.get("part")) is not None)
                return self.clarify("Which part do you mean?", options, intent.name)
            claim = claims[0]
        if not memory.tracks(claim):
            return self.clarify("That is not a step of this build. Which part do you mean?", (), intent.name)
        state = memory.state(claim)
        if state == ClaimState.SUPPORTED:
            return Response(
                f"Yes: {w.affirm(claim, memory)}.", "answer", grounded_on=(claim,), asserted=(claim,)
            )
        verdict = view.verdicts.get(claim)
        if state == ClaimState.CONTRADICTED:
            if memory.record(claim).source == "correction":
                text = f"No: you told me it is not true yet that {w.desc(claim)}."
            else:
                text = f"No: it does not look like {w.desc(claim)}{w.contradiction_detail(verdict)}."
            step = self.kb.step_of_claim(claim)
            if step is not None:
                text += f" {step.guidance}"
            return Response(text, "warning", grounded_on=(claim,))
        text = f"I can't confirm yet that {w.desc(claim)}. {w.insufficient_reason(claim, verdict)}"
        return Response(text.strip(), "answer", grounded_on=(claim,))

    def _history(self, intent: IntentLike, view: SessionView) -> Response:
        w, memory = self.words, view.memory
        done = memory.completed_steps()
        asserted = tuple(c for sid in done for c in self.kb.step(sid).claims)
        parts: list[str] = []
        if done:
            items = []
            for sid in done:
                item = w.step_done(sid, memory)
                completion = memory.completion_time(sid)
                if completion is not None:
                    how = w.source_phrase(completion.source)
                    item += f" ({how} at {w.clock(completion.t - view.t0)})"
                items.append(item)
            parts.append("So far: " + "; ".join(items) + ".")
        else:
            parts.append("Nothing is verified yet.")
        wrong = memory.contradicted()
        if wrong:
            parts.append(
                "Needs attention: it does not look like " + "; nor like ".join(w.desc(c) for c in wrong) + "."
            )
        todo = [self.kb.step(s).name.lower() for s in self.kb.step_order() if s not in done]
        if todo:
            parts.append("Still to do: " + ", ".join(todo) + ".")
        return Response(" ".join(parts), "answer", grounded_on=asserted + tuple(wrong), asserted=asserted)

    def _tools(self, intent: IntentLike, view: SessionView) -> Response:
        w = self.words
        sid = intent.slots.step or view.current_step()
        if sid is None:
            return Response("Every step is done; no tools are needed.", "answer")
        step = self.kb.step(sid)
        tools = [t for t in step.tools if t.strip().lower() not in ("none", "no tools", "")]
        if not tools:
            return Response(
                f"No tools are needed for step {w.step_number(sid)}, {step.name.lower()}.", "answer"
            )
        return Response(
            f"For step {w.step_number(sid)}, {step.name.lower()}, you need: {', '.join(tools)}.", "answer"
        )

    def _safety(self, intent: IntentLike, view: SessionView) -> Response:
        sid = intent.slots.step or view.current_step()
        notes: list[str] = []
        if sid is not None and self.kb.step(sid).safety:
            notes.append(self.kb.step(sid).safety or "")
        notes.extend(self.kb.safety)
        if not notes:
            return Response("I have no safety notes for this step.", "answer")
        return Response(" ".join(n if n.endswith(".") else n + "." for n in notes), "warning")

    def _troubleshooting(self, intent: IntentLike, view: SessionView) -> Response:
        w = self.words
        problem = intent.slots.problem
        current = intent.slots.step or view.current_step()
        if problem is not None:
            found = w.find_problem(problem, current)
            if found is not None:
                return Response(f"If {found.problem}: {found.fix}.", "guidance")
        step = self.kb.step(current) if current is not None else None
        if step is None or not step.troubleshooting:
            return self.clarify(
                "I don't know a fix for that. Tell me what happens when you try.", (), intent.name
            )
        known = "; ".join(t.problem for t in step.troubleshooting)
        return self.clarify(
            f"I don't know that problem. For {step.name.lower()}, common problems are: {known}.",
            (),
            intent.name,
        )

    # -- finishing ---------------------------------------------------------------------------------
    def _finish(self, response: Response, view: SessionView) -> Response:
        memory = view.memory
        bad = [
            c for c in response.asserted if not memory.tracks(c) or memory.state(c) != ClaimState.SUPPORTED
        ]
        if bad:  # a template bug; never let it reach the operator
            raise AssertionError(f"response asserts unsupported claims {bad}")
        evidence = {}
        for cid in response.grounded_on:
            verdict = view.verdicts.get(cid)
            entry: dict[str, Any] = {"state": str(memory.state(cid)) if memory.tracks(cid) else None}
            if verdict is not None:
                entry.update(
                    g_plus=round(verdict.g_plus, 4),
                    g_minus=round(verdict.g_minus, 4),
                    margin=round(verdict.margin, 4),
                )
            evidence[cid] = entry
        response = replace(response, evidence=evidence)
        if self.phraser is not None:
            try:
                text = self.phraser(response, {"evidence": evidence, "asserted": response.asserted})
            except Exception:  # the hook is optional; any failure falls back to the template
                text = None
            if isinstance(text, str) and text.strip():
                response = replace(response, text=text.strip())
        return response
