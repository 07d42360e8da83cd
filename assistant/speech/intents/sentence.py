"""The form of one utterance: its sentence type and the polarity of its statement clauses.

Rules 1-3 of :mod:`assistant.speech.intents.parser` (the module docstring there says what each one
means for the intent): which clauses ask and which state (a question inside a statement, a tag
question with or without its comma), the leading fillers and floor-holders stripped, and whether
the statements say the claim is true, not true, removed or uncertain. Kept apart from the parser
because it reads only words, never the KB's parts, steps or claims: the parser maps the form onto
the task.
"""

from __future__ import annotations

from dataclasses import dataclass

from rapidfuzz import fuzz

from assistant.speech.intents.text import clauses, normalize
from assistant.speech.intents.vocabulary import (
    AFFIRM_FIRST,
    AFFIRM_WEAK,
    AUX_QUESTION,
    DISCOURSE_SO,
    FILLERS,
    HEDGE_PHRASES,
    LEAD_PHRASES,
    MANNER_NEGATIVE,
    MANNER_NEGATIVE_PHRASES,
    MANNER_POSITIVE,
    NEGATION,
    POSITIVE_NEGATIONS,
    REMOVAL_PARTICLES,
    REMOVAL_PHRASES,
    REMOVAL_VERBS,
    REMOVAL_WORDS,
    UNCERTAIN_PHRASES,
    WH_QUESTION,
)

__all__ = [
    "TAG_QUESTIONS",
    "Polarity",
    "Utterance",
    "analyse",
    "has_phrase",
    "in_vocab",
    "negative_manner",
    "polarity",
    "unhedged",
]

Polarity = str  # "positive" | "negative" | "removal" | "uncertain"
# A question clause that only asks for agreement with the statement before it: "it is seated, is it?".
TAG_QUESTIONS = frozenset({
    "is it", "is not it", "is that right", "right", "yeah", "correct", "does it", "has it", "did i",
    "can you", "can you tell", "am i right", "or not", "is it not", "have i",
})  # fmt: skip
_NO_IDEA = (("no", "idea"), ("no", "clue"), ("not", "sure"))


def has_phrase(norm: str, phrases: tuple[str, ...]) -> bool:
    """Whether a normalised text holds one of ``phrases`` as whole words."""
    padded = f" {norm} "
    return any(f" {p} " in padded for p in phrases)


def _lead_phrase(words: list[str]) -> int:
    """Words of a floor-holding lead phrase ("hang on") that opens ``words`` (0 if none)."""
    for phrase in LEAD_PHRASES:
        n = len(phrase.split())
        if " ".join(words[:n]) == phrase:
            return n
    return 0


def unhedged(norm: str) -> str:
    """The text without its hedge phrases ("I think", "probably")."""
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
    if has_phrase(norm, UNCERTAIN_PHRASES):
        return "uncertain"
    norm = " ".join(t for t in norm.split() if t not in names or t in NEGATION)
    tokens = norm.split()
    if any(in_vocab(t, REMOVAL_WORDS) for t in tokens) or has_phrase(norm, REMOVAL_PHRASES):
        return "removal"
    for i, tok in enumerate(tokens):
        if in_vocab(tok, REMOVAL_VERBS):
            for j in range(i + 1, min(len(tokens), i + 6)):
                if tokens[j] in REMOVAL_PARTICLES and (j + 1 >= len(tokens) or tokens[j + 1] != "of"):
                    return "removal"
    for phrase in POSITIVE_NEGATIONS:
        norm = f" {norm} ".replace(f" {phrase} ", " ").strip()
    tokens = norm.split()
    if any(negative_manner(t) for t in tokens) or has_phrase(norm, MANNER_NEGATIVE_PHRASES):
        return "negative"
    if any(t in NEGATION and t != "no" for t in tokens) or "no longer" in norm:
        return "negative"
    return "positive"


def negative_manner(token: str) -> bool:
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
class Utterance:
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
            if len(words) >= n + 3 and tag in TAG_QUESTIONS and " " in tag:
                out += [(" ".join(words[:-n]), False), (tag, True)]
                break
        else:
            out.append((clause, mark))
    return out


def analyse(text: str) -> Utterance:
    """Split an utterance into its question and statement clauses (rule 1), leading fillers,
    floor-holders and closing particles stripped."""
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
    return Utterance(tokens, norm, question, asking, stated, weak_yes)
