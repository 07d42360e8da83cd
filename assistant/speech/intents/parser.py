"""Intent parsing of operator utterances: sentence type, polarity, then the KB's words.

``IntentParser(kb).parse(text, context)`` -> :class:`Intent` (name, slots {part, claim, step,
problem}, confidence, text, clarify/question/options, removal, hedged).

The rules, in the order they are tried:

1. **Sentence type.** A clause that ends with "?" or opens with a question word makes the utterance
   a question, even inside a statement ("I put it on, is it seated?"). A question is never a label:
   "is it seated?" is ``claim_status`` (the assistant says what it sees), not a confirmation.
2. **Polarity** of the statement clauses: *removal* ("I removed the housing", "took the gear out
   again", "the cover is off") and *negative* ("installed wrong", "not seated right", "I put it in
   incorrectly") both give ``correct`` (a removal sets ``removal=True``), so the claim is left not
   true; a negated modal ("it will not slide on", "it does not fit") is a problem
   (``troubleshooting``), not a state; "nothing wrong" reads positive; uncertainty ("I am not sure
   it is in") is a question about the claim, not a label.
3. **Hedges** ("I think", "probably") keep the statement's polarity and lower its confidence by
   ``hedge_factor``: the engine uses the confidence as the label's weight rho.
4. **Words from the KB** (:mod:`assistant.speech.intents.kb_terms`): part names and synonyms
   (fuzzy, for a recogniser that hears "opinion" for "pinion"), step numbers and titles, claim
   wording, troubleshooting problems.
5. **Ask back when unsure**: two parts that match about equally, a state word and a dialogue
   context that point at different claims, or "yes ... not" give ``clarify=True`` with a question.

Choice where the wording is open: a leading "yes" followed by a removal ("yes, I took it out") is a
removal, while "yes" followed by a negation ("yes, it is not in") is asked back.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from rapidfuzz import fuzz

from assistant.speech.intents.classifier import IntentClassifier, cue_vector
from assistant.speech.intents.kb_terms import KBTerms, MatchThresholds, PartHit
from assistant.speech.intents.sentence import (
    TAG_QUESTIONS,
    Polarity,
    analyse,
    has_phrase,
    in_vocab,
    negative_manner,
    polarity,
    unhedged,
)
from assistant.speech.intents.text import normalize
from assistant.speech.intents.types import Intent, IntentContext, IntentParserConfig, IntentSlots, as_context
from assistant.speech.intents.vocabulary import (
    AFFIRM_FIRST,
    AFFIRM_PHRASES,
    AFFIRM_STRONG,
    AUX_QUESTION,
    GENERIC_STATE,
    HEDGE_PHRASES,
    HELP_WORDS,
    MANNER_NEGATIVE,
    MANNER_POSITIVE,
    NEGATE_FIRST,
    PATTERNS,
    STATE_WORDS,
    STATUS_QUESTION,
)
from kb import TaskKB

__all__ = ["IntentParser", "Polarity", "polarity"]

_LABELS = ("part_query", "where_part", "confirm", "correct", "claim_status")
# A negative manner word the recogniser may split into a positive one ("incorrectly" -> "in correctly").
_SPLIT_NEGATIVES = ("in correctly", "in correct")
_IMPERATIVES = frozenset({"identify", "tell", "describe", "explain", "name", "show", "give"})
_WHETHER = frozenset({"whether"})
_TIME_WORDS = frozenset({"week", "month", "year", "time", "shift", "day", "weekend", "monday", "tuesday",
                         "wednesday", "thursday", "friday", "saturday", "sunday", "morning", "break"})  # fmt: skip
_LOOK_VERBS = frozenset({"look", "looks", "seem", "seems", "appear", "appears"})


class IntentParser:
    """The rules of the module docstring; with a ``classifier``, a learned second opinion on the name.

    With a classifier (:mod:`assistant.speech.intents.classifier`) the rules' intent stands unless
    the classifier names another intent with probability >= ``config.classifier_min_probability``;
    the utterance is then parsed again as that intent, so the slots still come from the KB's words.
    The classifier never makes a confirmation the rules did not find, and never reads a confirmation
    or correction the rules found as nothing (the classifier module says why).
    An utterance the rules ask back about keeps the question: the classifier knows no slots.
    """

    def __init__(
        self, kb: TaskKB, config: IntentParserConfig | None = None, classifier: IntentClassifier | None = None
    ) -> None:
        self.kb = kb
        self.config = config or IntentParserConfig()
        self.classifier = classifier
        cfg = self.config
        self.terms = KBTerms(kb, MatchThresholds(cfg.part_threshold, cfg.keyword_threshold, cfg.short_word))
        self._patterns = {
            name: [[group.split("|") for group in pattern.split()] for pattern in patterns]
            for name, patterns in PATTERNS.items()
        }

    def vocabulary(self) -> list[str]:
        """Names of the parts this build's steps use, e.g. as speech-to-text hotwords.

        A small recogniser does much better on "cover" or "small gear" when told to expect them, but
        a long list biases it: on the 18 shipped and 9 intent-test WAVs (tiny.en), the 4 names of the
        parts the steps use gave 22 of 27 correct intents, all 8 part names 21 (and two hallucinated
        "type six, type six, ..." loops), no hotwords 19. Synonyms are for this parser, not the
        recogniser; a task whose steps name no parts falls back to every part name.
        """
        used = [self.kb.part(p).name for step in self.kb.steps for p in step.parts]
        return list(dict.fromkeys(used or [part.name for part in self.kb.parts]))

    def match_parts(self, tokens: list[str]) -> list[PartHit]:
        return self.terms.match_parts(tokens)

    def _score(self, name: str, tokens: list[str]) -> float:
        return self.terms.pattern_score(self._patterns[name], tokens)

    # -- parsing -----------------------------------------------------------------------------------
    def parse(self, text: str, context: IntentContext | Mapping[str, Any] | None = None) -> Intent:
        """Parse one utterance; ``context`` may be an :class:`IntentContext` or the engine's dict."""
        return self.parse_many([(text, context)])[0]

    def parse_many(
        self, items: Sequence[tuple[str, IntentContext | Mapping[str, Any] | None]]
    ) -> list[Intent]:
        """:meth:`parse` for many (text, context) pairs, the classifier's encoder run once for all."""
        ruled = [self._parse(text, context) for text, context in items]
        asks = [
            i
            for i, ((text, _), r) in enumerate(zip(items, ruled, strict=True))
            if self._opinion_wanted(text, r)
        ]
        if self.classifier is not None and asks:
            texts = [items[i][0] for i in asks]
            cues = np.stack([self.sentence_cues(t) for t in texts])
            for i, (label, p) in zip(asks, self.classifier.classify(texts, cues), strict=True):
                ruled[i] = self._second_opinion(items[i][0], items[i][1], ruled[i], label, p)
        return [self._split_negative(text, intent) for (text, _), intent in zip(items, ruled, strict=True)]

    def _opinion_wanted(self, text: str, intent: Intent) -> bool:
        return self.classifier is not None and not intent.clarify and bool(normalize(text))

    @staticmethod
    def _split_negative(text: str, intent: Intent) -> Intent:
        if intent.name == "confirm" and not intent.clarify and has_phrase(normalize(text), _SPLIT_NEGATIVES):
            # "in correctly" is how the recogniser writes "incorrectly": never act on it as a yes
            return Intent(
                "confirm", intent.slots, round(intent.confidence * 0.5, 3), text, True,
                "Sorry, did you say correctly or incorrectly?", (), False, intent.hedged,
            )  # fmt: skip
        return intent

    def sentence_cues(self, text: str) -> np.ndarray:
        """The classifier's sentence-type cues of ``text`` (rules 1 and 2: question, polarity)."""
        if not normalize(text):
            return cue_vector(False, "positive")
        u = analyse(text)
        return cue_vector(u.question, polarity(u.stated, self.terms.part_words) if u.stated else "positive")

    def _second_opinion(
        self,
        text: str,
        context: IntentContext | Mapping[str, Any] | None,
        intent: Intent,
        label: str,
        p: float,
    ) -> Intent:
        ruled = "removal" if intent.name == "correct" and intent.removal else intent.name
        if label == ruled or p < self.config.classifier_min_probability:
            return intent
        if label == "confirm":
            # never a confirmation the rules did not find: a false "yes" shows work as done that is
            # not (in the live evaluation a garbled transcript after a confirmation request was one)
            return intent
        if label == "unknown" and ruled in ("confirm", "correct", "removal"):
            # never drop what the operator said about the work: "no, that is wrong", heard as "no,
            # nothing wrong", is still a no (read as nothing, a false support showed instead)
            return intent
        return self._parse(text, context, forced=(label, 0.9 * p))

    def _parse(
        self,
        text: str,
        context: IntentContext | Mapping[str, Any] | None = None,
        forced: tuple[str, float] | None = None,
    ) -> Intent:
        ctx = as_context(context)
        if not normalize(text):
            return Intent("unknown", IntentSlots(), 0.0, text)
        u = analyse(text)
        norm, tokens, question, asking, stated = u.norm, u.tokens, u.question, u.asking, u.stated
        pol = polarity(stated, self.terms.part_words) if stated else "positive"
        hedged = has_phrase(norm, HEDGE_PHRASES)
        hits = self.match_parts(tokens)
        part_hit = hits[0] if hits else None
        ambiguous = (
            len(hits) > 1
            and hits[0].score < 100.0
            and hits[0].score - hits[1].score <= self.config.ambiguity_gap
        )
        step_ref = self.terms.step_reference(tokens)
        if pol == "positive" and stated and any(h.start > 0 and tokens[h.start - 1] == "no" for h in hits):
            pol = "negative"  # "no housing on the fixture" (but "no gap" is a seating word)

        def make(name: str, conf: float, **slots: Any) -> Intent:
            part = slots.pop("part", part_hit.part if part_hit else None)
            removal = bool(slots.pop("removal", False))
            if part_hit is not None and part == part_hit.part:
                conf *= part_hit.score / 100.0
            if hedged and name in ("confirm", "correct"):
                conf *= self.config.hedge_factor
            if ambiguous and name in _LABELS:
                options = tuple(h.part for h in hits[:2])
                names = " or the ".join(self.kb.part(p).name for p in options)
                return Intent(
                    name, IntentSlots(part=None, **slots), round(conf, 3), text, True,
                    f"Did you mean the {names}?", options, removal, hedged,
                )  # fmt: skip
            return Intent(name, IntentSlots(part=part, **slots), round(min(1.0, conf), 3), text,
                          removal=removal, hedged=hedged)  # fmt: skip

        def statement(name: str, conf: float, removal: bool = False) -> Intent:
            return self._statement(name, conf, tokens, text, ctx, make, hits, step_ref, removal)

        if forced is not None:
            return self._forced(*forced, norm, text, make, statement)
        if len(tokens) == 1 and tokens[0] in ("what", "pardon", "sorry", "huh", "eh"):
            return make("repeat", 0.8, part=None)
        if self._score("repeat", tokens):
            return make("repeat", 0.9 * self._score("repeat", tokens) / 100, part=None)
        first = tokens[0]
        strong_yes = (len(tokens) == 1 and first in AFFIRM_FIRST) or in_vocab(first, AFFIRM_STRONG, 88.0)
        if not question and (strong_yes or has_phrase(" ".join(tokens[:4]), AFFIRM_PHRASES)):
            if pol == "removal":
                return statement("correct", 0.85, removal=True)
            if pol == "negative":
                return Intent("confirm", IntentSlots(), 0.4, text, True, "Sorry, is that a yes or a no?")
            if pol == "uncertain":
                return statement("claim_status", 0.7)
            return statement("confirm", 0.9)
        if first in NEGATE_FIRST and not question:
            return statement("correct", 0.9, removal=pol == "removal")
        asks_state = any(any(self._state_word(t) for t in c.split()) for c in asking)
        if (
            asks_state
            and "robot" not in tokens
            and has_phrase(norm, ("check if", "check whether", "see if", "see whether", "tell if"))
        ):
            return statement("claim_status", 0.8)  # "can you check if the cap is fitted?" asks me
        score = self._score("request_check", tokens)
        if score:
            return make("request_check", 0.9 * score / 100)
        problem = self.terms.match_problem(norm)
        # "the gear is on the wrong shaft" said as a statement is a correction first, a problem second
        wrong_state = (
            not question
            and any(negative_manner(t) for t in stated.split())
            and not any(t in HELP_WORDS for t in tokens)
            and not (problem is not None and fuzz.ratio(unhedged(norm), normalize(problem[1])) >= 90.0)
            and not (  # "I'm stuck here, the gear is on the wrong shaft": the problem, told as one
                problem is not None
                and fuzz.partial_ratio(normalize(problem[1]), norm) >= 90.0
                and (self._trouble(tokens) or any(t in HELP_WORDS for t in tokens))
            )
        )
        if problem is not None and problem[2] >= self.config.strong_problem and not wrong_state:
            return make(
                "troubleshooting", 0.9 * problem[2] / 100, step=problem[0], problem=problem[1], part=None
            )
        if pol == "removal":
            return statement("correct", 0.8, removal=True)
        pleads = any(t in HELP_WORDS for t in tokens) or has_phrase(
            norm, ("what should i do", "what do i do")
        )
        if problem is not None and problem[2] >= self.config.problem_threshold and not wrong_state and pleads:
            return make(  # "the bearing tilts in the bore, what should I do?" is that problem
                "troubleshooting", 0.85 * problem[2] / 100, step=problem[0], problem=problem[1], part=None
            )
        state_words = any(self._state_word(t) for t in tokens)
        status_question = any(
            (
                c.split()[0] in STATUS_QUESTION
                or "if" in c.split()
                or any(in_vocab(w, _WHETHER) for w in c.split())
            )
            and any(self._state_word(t) for t in c.split())
            for c in asking
        ) or any(
            ("look" in c.split() or "looks" in c.split())
            and (
                (part_hit is not None and has_phrase(c, ("how does", "how do")))
                or (
                    c.split()[0] in STATUS_QUESTION
                    and any(t in MANNER_POSITIVE or t in ("okay", "ok") for t in c.split())
                )
            )
            for c in asking
        )  # "how does the cover look?", "does it look okay?"
        looks_fine = any(t in _LOOK_VERBS for t in stated.split()) and any(
            t in MANNER_POSITIVE or t in ("okay", "ok") for t in stated.split()
        )  # "the housing looks good"
        if status_question and step_ref is not None:
            return statement("claim_status", 0.85)  # "is step two done?" is not the current-step question
        trouble = self._trouble(tokens)
        named = part_hit is not None or step_ref is not None
        imperative = in_vocab(first, _IMPERATIVES)
        if (
            question
            and stated
            and any(c in TAG_QUESTIONS for c in asking)
            and (state_words or pol == "uncertain")
        ):
            return statement("claim_status", 0.8)  # "I think the cover is seated, is it?" asks
        if stated and named and (state_words or looks_fine) and not trouble and not imperative:
            # a statement about a named part or step: a label, even with a question after it
            # ("the housing is on, what next?" - the acknowledgement says what is next)
            if pol == "negative":
                return statement("correct", 0.75)
            if pol == "uncertain":
                return statement("claim_status", 0.75)
            if any(in_vocab(t, STATE_WORDS) for t in stated.split()) or (looks_fine and pol == "positive"):
                return statement("confirm", 0.75)
        if question and part_hit is not None and "where" in tokens:
            return make("where_part", 0.9)  # "where am I meant to fit the lid?" names a part
        # "book me a day off next week" names a date, not the next step
        step_tokens = [
            t
            for i, t in enumerate(tokens)
            if not (t == "next" and tokens[i + 1 : i + 2] and tokens[i + 1] in _TIME_WORDS)
        ]
        says_next = any(
            t == "next" and (i + 1 >= len(step_tokens) or step_tokens[i + 1] != "to")
            for i, t in enumerate(step_tokens)
        )
        for name in (
            *(("next_strong",) if says_next else ()),  # "what am I doing next?" asks for the next step
            "current_strong",
            "history_strong",
            "next_strong",
            "why_not",
            "safety",
            "tools_strong",
            "history",
            "next_step",
            "tools_weak",
            "current_step",
        ):
            score = self._score(name, step_tokens)
            if score:
                label = name.removesuffix("_strong").removesuffix("_weak")
                label = {"current": "current_step", "next": "next_step"}.get(label, label)
                return make(label, 0.9 * score / 100, part=None)
        if status_question:
            return statement("claim_status", 0.85)
        if problem is not None and problem[2] >= self.config.problem_threshold and not wrong_state:
            return make(
                "troubleshooting", 0.85 * problem[2] / 100, step=problem[0], problem=problem[1], part=None
            )
        pointing = part_hit is not None or any(
            t in ("it", "this", "that", "one", "these", "them") or t in self.terms.part_words for t in tokens
        )  # "where does the gear go" (which gear: asked back later), not "where is the bathroom"
        if question and pointing and self._score("where_part", tokens):
            return make("where_part", 0.9 * self._score("where_part", tokens) / 100)
        score = self._score("part_query", tokens)
        imperative = in_vocab(
            first, frozenset({"identify", "tell", "describe", "explain", "name", "show", "give"})
        )
        what_about = part_hit is not None and (
            first in ("what", "which")
            or any(c.split()[0] in AUX_QUESTION and "what" in c.split() for c in asking)
        )  # "could you tell me what the cap is?"
        if (score and (question or imperative)) or (question and what_about):
            return make("part_query", 0.85 * max(score, 90.0) / 100)
        if not question:
            if pol == "uncertain" and state_words:
                return statement("claim_status", 0.75)
            if trouble:
                return make("troubleshooting", 0.6 * trouble / 100, part=None)
            if pol == "negative" and (named or state_words or ctx.asked_claim is not None):
                return statement("correct", 0.7)  # "not quite", said to an open question
            if any(in_vocab(t, STATE_WORDS) for t in tokens) and (
                named or self.terms.predicate_claims(tokens, GENERIC_STATE)
            ):
                return statement("confirm", 0.75)
            if u.weak_yes and pol == "positive" and any(in_vocab(t, STATE_WORDS) for t in tokens):
                return statement("confirm", 0.7)  # "okay, it is in": the leading okay was a yes
        return Intent("unknown", IntentSlots(), 0.0, text)

    def _forced(
        self,
        label: str,
        conf: float,
        norm: str,
        text: str,
        make: Callable[..., Intent],
        statement: Callable[..., Intent],
    ) -> Intent:
        """The utterance as the intent the classifier named, with the slots the rules find for it."""
        if label in ("confirm", "correct", "claim_status"):
            return statement(label, conf)
        if label == "removal":
            return statement("correct", conf, removal=True)
        if label == "troubleshooting":
            problem = self.terms.match_problem(norm)
            if problem is not None and problem[2] >= self.config.problem_threshold:
                return make("troubleshooting", conf, step=problem[0], problem=problem[1], part=None)
            return make("troubleshooting", conf, part=None)
        if label in ("where_part", "part_query", "request_check"):
            return make(label, conf)
        if label == "unknown":
            return Intent("unknown", IntentSlots(), 0.0, text)
        return make(label, conf, part=None)

    @staticmethod
    def _state_word(token: str) -> bool:
        return in_vocab(token, STATE_WORDS) or token in MANNER_POSITIVE or in_vocab(token, MANNER_NEGATIVE)

    def _trouble(self, tokens: list[str]) -> float:
        """A problem described in the operator's words: a negated modal or a trouble word.

        "it does not look right" is about the state (a correction), not a problem.
        """
        if any(t in _LOOK_VERBS for t in tokens) or has_phrase(
            " ".join(tokens), ("did not", "has not", "have not")
        ):
            return 0.0  # "it did not go in properly" reports a state
        return self._score("trouble_cue", tokens)

    def _statement(
        self,
        name: str,
        conf: float,
        tokens: list[str],
        text: str,
        ctx: IntentContext,
        make: Callable[..., Intent],
        hits: list[PartHit],
        step_ref: str | None,
        removal: bool = False,
    ) -> Intent:
        """A label (or a question about one): find the claim from the part named, the step, the state
        word or the dialogue context."""
        kb = self.kb
        if hits:
            part = hits[0].part
            claims = self.terms.claims_of_part(part)
            if len(claims) > 1:
                claims = [c for c in claims if c in ctx.pending] or claims
            return make(name, conf, claim=claims[0] if len(claims) == 1 else None, removal=removal)
        if step_ref is not None:
            step_claims = kb.step(step_ref).claims
            claim = step_claims[0] if len(step_claims) == 1 else None
            part = kb.claim(claim).entities.get("part") if claim is not None else None
            return make(name, conf, claim=claim, part=part, step=step_ref, removal=removal)
        predicate = self.terms.predicate_claims(tokens, GENERIC_STATE)
        context_claim = ctx.asked_claim
        if context_claim is None and name == "correct" and ctx.last_claim in self.terms.claim_words:
            context_claim = ctx.last_claim  # "no, that is wrong" is about what was just said
        if context_claim is None and ctx.acted_claim in self.terms.claim_words:
            context_claim = ctx.acted_claim  # else about the part the operator has just put in place
        if context_claim is None:
            in_step = [
                c for c in ctx.pending if ctx.current_step is None or c in kb.step(ctx.current_step).claims
            ]
            context_claim = in_step[0] if len(in_step) == 1 else None
        if predicate and context_claim is not None and context_claim not in predicate:
            # the state word ("seated") and the dialogue point at different claims: ask
            options = tuple(
                dict.fromkeys(
                    p
                    for c in (context_claim, *predicate)
                    if (p := kb.claim(c).entities.get("part")) is not None
                )
            )
            names = " or the ".join(kb.part(p).name for p in options) or "which part"
            return Intent(
                name, IntentSlots(), round(conf * 0.5, 3), text, True, f"Do you mean the {names}?", options,
                removal,
            )  # fmt: skip
        claim = (
            context_claim if context_claim is not None else (predicate[0] if len(predicate) == 1 else None)
        )
        part = kb.claim(claim).entities.get("part") if claim is not None else None
        return make(name, conf, claim=claim, part=part, removal=removal)
