"""Operator phrasings for the paraphrase set, written apart from the parser's keyword lists.

These templates are written from how operators talk at a fixture, not from the parser: this module
imports nothing (in particular not ``assistant.speech.intents.vocabulary``), and a test checks that
the generator never imports the parser's package. Each intent has two disjoint template lists:

* ``dev`` - the phrasings the parser may be tuned on (:mod:`clients.intents_eval.templates_dev`);
* ``heldout`` - the phrasings the reported figures come from; the parser was not tuned on them.

History, so the figures can be judged: a first held-out list was used for the first report (intent
accuracy 0.923 gearbox / 0.926 bearing_block after tuning on dev only, its failures unread); it was
then folded into dev (``_FORMER_HELDOUT``) and tuned on. A second held-out list, written after
that, scored 0.930 / 0.923 intent and 0.978 / 0.981 slot accuracy once; it was folded into dev
(``_SECOND_HELDOUT``) and tuned on too. The present held-out list was written after that and
scored once: intent 0.983 / 0.969, slots 0.989 / 0.997 (gearbox / bearing_block); after a fix of
one bug in its failures (a letter match across words, "of the housing" read as "other housing") the
slots were 0.993 / 0.997. Its remaining failures were then read and the parser tuned on them (a
leading "hang on" read as the state "on", "what part am I holding up" read as "what is holding me
up", "what am I doing next" read as the current step, "where are we in the steps", a misspelling
nearer "correctly" than "incorrectly", a described problem followed by "what should I do"), and it
was folded into dev (``_THIRD_HELDOUT``, with its lead-ins). A fourth list and lead-ins were written
after that, without reading the parser or running it, and scored once: intent 0.812 / 0.797, slots
0.886 / 0.907 - the earlier lists had been written by the parser's author, and phrasings written
apart from it showed how much of their score was shared style (British "what's this bit then",
"that's step one sorted", "the cover's come out again", tag questions "... is it?", "yeah so" as an
opening, "next week" as a date). The parser was tuned on its failures and it was folded into dev
(``_FOURTH_HELDOUT``). The present held-out list and lead-ins were written after that, again without
reading or running the parser and in a different voice than the fourth, and scored once (figures in the
README).

Placeholders, filled from the KB by :mod:`clients.intents_eval.paraphrases`:
``{part}`` a part name or synonym, ``{pp}`` / ``{past}`` / ``{verb}`` the participle, past and base
form of the claim's step verb (from the step title), ``{claim}`` the claim text, ``{n}`` the step
number (word or digit), ``{problem}`` a troubleshooting problem, ``{cf}`` a counterfactual
description of the claim.

Labels: an intent name, or ``removal`` for a correction that says the part was taken off or out.
A template's ``mode`` says how the case is grounded: ``part`` (names a part), ``context`` (refers to
the claim the assistant just asked about), ``step`` (names the step by number), ``problem``,
``cf`` (a counterfactual description), or ``plain``.
"""

from __future__ import annotations

from typing import Final

from clients.intents_eval.templates_dev import DEV_TEMPLATES

__all__ = ["FILLERS", "TEMPLATES", "Template"]

Template = tuple[str, str, str]  # (label, mode, text)

_HELDOUT: Final[list[Template]] = [
    ("part_query", "plain", "this one, what is it?"),
    ("part_query", "plain", "what've I picked up here, d'you know?"),
    ("part_query", "part", "the {part}, what's that then?"),
    ("part_query", "part", "remind me what the {part} looks like"),
    ("where_part", "part", "{part} goes where?"),
    ("where_part", "part", "where does this {part} want to go?"),
    ("where_part", "part", "show me where to stick the {part}"),
    ("where_part", "part", "where's the {part} sit on this?"),
    ("next_step", "plain", "what's the next job?"),
    ("next_step", "plain", "and the next bit?"),
    ("next_step", "plain", "tell us what's next"),
    ("next_step", "plain", "what do I do after that, then?"),
    ("current_step", "plain", "what step's this, then?"),
    ("current_step", "plain", "which step have we got now?"),
    ("current_step", "plain", "where've we got to?"),
    ("current_step", "plain", "this is what step?"),
    ("why_not", "plain", "why's it not moving on, I've done it"),
    ("why_not", "plain", "why's this step not cleared yet?"),
    ("why_not", "plain", "it's not going on to the next one, is it broken?"),
    ("why_not", "plain", "why hasn't it ticked this one off yet?"),
    ("history", "plain", "whatt have I done up to here?"),
    ("history", "plain", "go over what I've done, quick"),
    ("history", "plain", "how many are done now?"),
    ("history", "plain", "what's finished, what's not?"),
    ("tools", "plain", "does this one ned a tool?"),
    ("tools", "plain", "what am I using for this, just my hands?"),
    ("tools", "plain", "what kit's this need?"),
    ("tools", "plain", "what tool d'you want me to use?"),
    ("safety", "plain", "can I trap my fingers on this?"),
    ("safety", "plain", "glasses on for this one or not?"),
    ("safety", "plain", "is it alright to do this one with gloves on?"),
    ("safety", "plain", "what's the safety bit for this step?"),
    ("repeat", "plain", "sorry, you cut out there"),
    ("repeat", "plain", "one more time, sorry"),
    ("repeat", "plain", "you what?"),
    ("repeat", "plain", "say that agan?"),
    ("request_check", "part", "get the robot on the {part}, will you?"),
    ("request_check", "part", "robot, chek that {part}"),
    ("request_check", "part", "can I get a check on the {part}?"),
    ("request_check", "plain", "check that for me, would you?"),
    ("troubleshooting", "problem", "{problem} again"),
    ("troubleshooting", "problem", "right, {problem}, now what do I do?"),
    ("troubleshooting", "problem", "it's no good, {problem}"),
    ("troubleshooting", "problem", "it's playing up, {problem}"),
    ("confirm", "part", "sorted the {part}, it's {pp}"),
    ("confirm", "part", "that's the {part} in, I think"),
    ("confirm", "part", "just {past} the {part}, it's fine"),
    ("confirm", "claim", "yep, {claim}"),
    ("confirm", "step", "step {n}'s done and dusted"),
    ("confirm", "context", "done it, yeah"),
    ("correct", "part", "it's not {pp} right, the {part}"),
    ("correct", "part", "I think the {part} got {pp} wrong"),
    ("correct", "part", "wait, the {part}'s upside down"),
    ("correct", "part", "the {part} still isn't sat properly"),
    ("correct", "context", "no, that's not in"),
    ("correct", "cf", "{cf} by the look of it"),
    ("removal", "part", "sorry, the {part}'s back out"),
    ("removal", "part", "the {part} popped back out again"),
    ("removal", "part", "pulling the {part} out, it's not right"),
    ("removal", "part", "just knocked the {part} off"),
    ("removal", "part", "the {part}'s off again, I'm redoing it"),
    ("removal", "part", "the {part} dropped out when I turned it"),
    ("claim_status", "part", "the {part}'s {pp} now, isn't it?"),
    ("claim_status", "part", "the {part} is {pp}, right?"),
    ("claim_status", "part", "not sure if the {part}'s in right"),
    ("claim_status", "part", "{part} look alright to you?"),
    ("claim_status", "context", "that alright?"),
    ("claim_status", "context", "that's on, innit?"),
    ("unknown", "plain", "is it half five yet?"),
    ("unknown", "plain", "what's the canteen doing today?"),
    ("unknown", "plain", "tell Dave I'll be five minutes"),
    ("unknown", "plain", "has anyone seen my phone?"),
]

TEMPLATES: Final[dict[str, list[Template]]] = {
    "dev": DEV_TEMPLATES,
    "heldout": _HELDOUT,
}

# Lead-ins people add before a sentence; one list per split as well.
FILLERS: Final[dict[str, list[str]]] = {
    "dev": [
        "okay, ", "um, ", "so ", "right, then, ", "hey, ", "alright, ", "uh, ", "well, ", "listen, ",
        "ok so ", "er, ", "okay so ", "hmm, ", "look, ", "now then, ",
        "erm, ", "so then, ", "oh, ", "ok, ", "hang on, ",  # the third held-out list's, folded in
        "actually, ", "yeah so ", "right so ", "ah, ", "just quickly, ",  # the fourth's
    ],
    "heldout": ["so yeah, ", "yeah, ", "ey up, ", "mate, ", "go on then, "],
}  # fmt: skip
