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
from dataclasses import dataclass
from typing import Any

import numpy as np
from rapidfuzz import fuzz

from assistant.speech.intents.classifier import IntentClassifier, cue_vector
from assistant.speech.intents.kb_terms import KBTerms, MatchThresholds, PartHit
from assistant.speech.intents.text import clauses, normalize
from assistant.speech.intents.types import Intent, IntentContext, IntentParserConfig, IntentSlots, as_context
from assistant.speech.intents.vocabulary import (
    AFFIRM_FIRST,
    AFFIRM_PHRASES,
    AFFIRM_STRONG,
    AFFIRM_WEAK,
    AUX_QUESTION,
    DISCOURSE_SO,
    FILLERS,
    GENERIC_STATE,
    HEDGE_PHRASES,
    HELP_WORDS,
    LEAD_PHRASES,
    MANNER_NEGATIVE,
    MANNER_NEGATIVE_PHRASES,
    MANNER_POSITIVE,
    NEGATE_FIRST,
    NEGATION,
    PATTERNS,
    POSITIVE_NEGATIONS,
    REMOVAL_PARTICLES,
    REMOVAL_PHRASES,
    REMOVAL_VERBS,
    REMOVAL_WORDS,
    STATE_WORDS,
    STATUS_QUESTION,
    UNCERTAIN_PHRASES,
    WH_QUESTION,
)
from kb import TaskKB

__all__ = ["IntentParser", "Polarity", "polarity"]

Polarity = str  # "positive" | "negative" | "removal" | "uncertain"
_LABELS = ("part_query", "where_part", "confirm", "correct", "claim_status")
# A negative manner word the recogniser may split into a positive one ("incorrectly" -> "in correctly").
_SPLIT_NEGATIVES = ("in correctly", "in correct")
_IMPERATIVES = frozenset({"identify", "tell", "describe", "explain", "name", "show", "give"})
_WHETHER = frozenset({"whether"})
# A question clause that only asks for agreement with the statement before it: "it is seated, is it?".
_TAG_QUESTIONS = frozenset({
    "is it", "is not it", "is that right", "right", "yeah", "correct", "does it", "has it", "did i",
    "can you", "can you tell", "am i right", "or not", "is it not", "have i",
})  # fmt: skip
_TIME_WORDS = frozenset({"week", "month", "year", "time", "shift", "day", "weekend", "monday", "tuesday",
                         "wednesday", "thursday", "friday", "saturday", "sunday", "morning", "break"})  # fmt: skip
_NO_IDEA = (("no", "idea"), ("no", "clue"), ("not", "sure"))
_LOOK_VERBS = frozenset({"look", "looks", "seem", "seems", "appear", "appears"})


def _has_phrase(norm: str, phrases: tuple[str, ...]) -> bool:
    padded = f" {norm} "
    return any(f" {p} " in padded for p in phrases)


def _lead_phrase(words: list[str]) -> int:
    """Words of a floor-holding lead phrase ("hang on") that opens ``words`` (0 if none)."""
    for phrase in LEAD_PHRASES:
        n = len(phrase.split())
        if " ".join(words[:n]) == phrase:
            return n
    return 0


def _unhedged(norm: str) -> str:
    for phrase in HEDGE_PHRASES:
        norm = f" {norm} ".replace(f" {phrase} ", " ").strip()
    return norm


def in_vocab(token: str, words: frozenset[str], threshold: float = 85.0) -> bool:
    """Exact membership, or a one-letter slip of a word of five letters or more ("croked")."""
    if token in words:
        return True
    if len(token) < 5:
        return False
    return any(
        len(w) >= 5 and abs(len(w) - len(token)) <= 1 and fuzz.ratio(token, w) >= threshold for w in words
    )


def polarity(norm: str, names: frozenset[str] = frozenset()) -> Polarity:
    """Polarity of a normalised statement (rule 2 of the module docstring).

    ``names`` are the words of the task's part names: "unsealed bearing" says nothing about removal.
    """
    if _has_phrase(norm, UNCERTAIN_PHRASES):
        return "uncertain"
    norm = " ".join(t for t in norm.split() if t not in names or t in NEGATION)
    tokens = norm.split()
    if any(in_vocab(t, REMOVAL_WORDS) for t in tokens) or _has_phrase(norm, REMOVAL_PHRASES):
        return "removal"
    for i, tok in enumerate(tokens):
        if in_vocab(tok, REMOVAL_VERBS):
            for j in range(i + 1, min(len(tokens), i + 6)):
                if tokens[j] in REMOVAL_PARTICLES and (j + 1 >= len(tokens) or tokens[j + 1] != "of"):
                    return "removal"
    for phrase in POSITIVE_NEGATIONS:
        norm = f" {norm} ".replace(f" {phrase} ", " ").strip()
    tokens = norm.split()
    if any(_negative_manner(t) for t in tokens) or _has_phrase(norm, MANNER_NEGATIVE_PHRASES):
        return "negative"
    if any(t in NEGATION and t != "no" for t in tokens) or "no longer" in norm:
        return "negative"
    return "positive"


def _negative_manner(token: str) -> bool:
    """A negative manner word, or a slip of one that is not nearer a positive one ("correectly" is
    "correctly", a letter away, not "incorrectly", two away)."""
    if token in MANNER_NEGATIVE:
        return True
    if token in MANNER_POSITIVE or not in_vocab(token, MANNER_NEGATIVE):
        return False
    near_neg = max(fuzz.ratio(token, w) for w in MANNER_NEGATIVE)
    near_pos = max((fuzz.ratio(token, w) for w in MANNER_POSITIVE), default=0.0)
    return near_neg > near_pos


@dataclass(frozen=True, slots=True)
class _Utterance:
    """An utterance after the sentence-type analysis (rule 1), leading fillers stripped."""

    tokens: list[str]
    norm: str
    question: bool
    asking: list[str]  # the question clauses
    stated: str  # the statement clauses
    weak_yes: bool  # a leading "okay" / "right" was stripped


def _is_question_clause(clause: str, mark: bool) -> bool:
    words = clause.split()
    if mark or words[0] in WH_QUESTION or words[0] in AUX_QUESTION:
        return True
    if words[-1] in WH_QUESTION or words[-2:] == ["where", "to"]:
        return True  # "got the cap here, where to"
    # "... where does it go", "in which spot does the cap go"
    return any(
        w in WH_QUESTION and any(b in AUX_QUESTION for b in words[i + 1 : i + 4]) for i, w in enumerate(words)
    )


def _split_tag(parts: list[tuple[str, bool]]) -> list[tuple[str, bool]]:
    """A statement that ends in a tag question without a comma ("the cap is fitted is it") becomes
    the statement and the tag, as if the comma had been heard."""
    out = []
    for clause, mark in parts:
        words = clause.split()
        for n in (3, 2):
            tag = " ".join(words[-n:])
            if len(words) >= n + 3 and tag in _TAG_QUESTIONS and " " in tag:
                out += [(" ".join(words[:-n]), False), (tag, True)]
                break
        else:
            out.append((clause, mark))
    return out


def _analyse(text: str) -> _Utterance:
    parts = _split_tag(clauses(text) or [(normalize(text), False)])
    weak_yes = False
    cleaned: list[tuple[str, bool]] = []
    for clause, mark in parts:
        words = clause.split()
        if not cleaned:  # strip leading fillers while something follows
            while len(words) > 1 and (
                (words[0] in AFFIRM_FIRST and words[1] in DISCOURSE_SO and len(words) > 2)
                or words[0] in FILLERS
                or words[0] in AFFIRM_WEAK
                or (words[0] == "now" and words[1] == "then")
                or (words[0] == "look" and len(words) > 3 and words[1] not in ("at", "for"))
                or _lead_phrase(words) > 0
            ):
                lead = _lead_phrase(words)
                if lead and len(words) > lead:
                    words = words[lead:]
                    continue
                if lead:
                    break
                if words[0] in AFFIRM_FIRST and words[1] in DISCOURSE_SO and len(words) > 2:
                    words = words[2:]  # "yeah so ...", "right so ...": an opening, not an answer
                    continue
                weak_yes |= words[0] in AFFIRM_WEAK
                pair = words[0] in AFFIRM_WEAK | FILLERS | {"now"} and words[1] == "then"  # "so then, ..."
                words = words[2:] if pair else words[1:]
            rest_follows = len(parts) > len(cleaned) + 1
            if (
                words
                and rest_follows
                and (
                    all(w in FILLERS or w in AFFIRM_WEAK or w in ("then", "now", "look") for w in words)
                    or _lead_phrase(words) == len(words)  # "hang on, ..."
                )
            ):
                weak_yes |= any(w in AFFIRM_WEAK for w in words)
                continue
        if len(words) > 2 and tuple(words[:2]) in _NO_IDEA and words[2] in WH_QUESTION:
            words = words[2:]  # "no clue what this one is": the embedded question is the request
        if len(words) > 3 and words[-1] == "then" and words[-2] not in ("and", "what", "now"):
            words = words[:-1]  # "what's this bit then": a closing particle, not "what then"
        if words:
            cleaned.append((" ".join(words), mark))
    if not cleaned:
        cleaned = [(normalize(text), "?" in text)]
    norm = " ".join(c for c, _ in cleaned)
    tokens = norm.split()
    asking = [c for c, mark in cleaned if _is_question_clause(c, mark)]
    question = bool(asking) and (
        text.strip().endswith("?") or tokens[0] in WH_QUESTION or tokens[0] in AUX_QUESTION
        or any(c == cleaned[-1][0] for c in asking) or len(cleaned) == 1
    )  # fmt: skip
    stated = " ".join(c for c, _ in cleaned if c not in asking) if question else norm
    return _Utterance(tokens, norm, question, asking, stated, weak_yes)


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
        if intent.name == "confirm" and not intent.clarify and _has_phrase(normalize(text), _SPLIT_NEGATIVES):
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
        u = _analyse(text)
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
        u = _analyse(text)
        norm, tokens, question, asking, stated = u.norm, u.tokens, u.question, u.asking, u.stated
        pol = polarity(stated, self.terms.part_words) if stated else "positive"
        hedged = _has_phrase(norm, HEDGE_PHRASES)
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
        if not question and (strong_yes or _has_phrase(" ".join(tokens[:4]), AFFIRM_PHRASES)):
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
            and _has_phrase(norm, ("check if", "check whether", "see if", "see whether", "tell if"))
        ):
            return statement("claim_status", 0.8)  # "can you check if the cap is fitted?" asks me
        score = self._score("request_check", tokens)
        if score:
            return make("request_check", 0.9 * score / 100)
        problem = self.terms.match_problem(norm)
        # "the gear is on the wrong shaft" said as a statement is a correction first, a problem second
        wrong_state = (
            not question
            and any(_negative_manner(t) for t in stated.split())
            and not any(t in HELP_WORDS for t in tokens)
            and not (problem is not None and fuzz.ratio(_unhedged(norm), normalize(problem[1])) >= 90.0)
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
        pleads = any(t in HELP_WORDS for t in tokens) or _has_phrase(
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
                (part_hit is not None and _has_phrase(c, ("how does", "how do")))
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
            and any(c in _TAG_QUESTIONS for c in asking)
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
        if any(t in _LOOK_VERBS for t in tokens) or _has_phrase(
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
