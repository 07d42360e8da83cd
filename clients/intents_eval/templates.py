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
was folded into dev (``_THIRD_HELDOUT``, with its lead-ins). The present held-out list and lead-ins
were written after that, without reading the parser or running it, and scored once (figures in the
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
    ("part_query", "plain", "what's this bit then?"),
    ("part_query", "plain", "no clue what this one is, help me out"),
    ("part_query", "plain", "which bit have I picked up here?"),
    ("part_query", "part", "what's a {part} look like?"),
    ("where_part", "part", "{part}, where's it go?"),
    ("where_part", "part", "where's this {part} live then?"),
    ("where_part", "part", "where am I sticking the {part}?"),
    ("where_part", "part", "got the {part} here, where to?"),
    ("next_step", "plain", "right, what's after that?"),
    ("next_step", "plain", "what do I crack on with now?"),
    ("next_step", "plain", "where to next?"),
    ("next_step", "plain", "what's coming up?"),
    ("current_step", "plain", "what step we on?"),
    ("current_step", "plain", "which bit of the job am I on?"),
    ("current_step", "plain", "remind me what I'm meant to be doing"),
    ("current_step", "plain", "what number step is this?"),
    ("why_not", "plain", "why's it not letting me carry on?"),
    ("why_not", "plain", "how come it won't go forward?"),
    ("why_not", "plain", "it's still on the same step, why?"),
    ("why_not", "plain", "what's it waiting on me for?"),
    ("history", "plain", "what've I done so far then?"),
    ("history", "plain", "run me through what's done"),
    ("history", "plain", "how many steps have I got through?"),
    ("history", "plain", "which ones have I ticked off?"),
    ("tools", "plain", "do I want a spanner for this?"),
    ("tools", "plain", "what do I need to grab for this one?"),
    ("tools", "plain", "any kit I need for this?"),
    ("tools", "plain", "should I be using a mallet here?"),
    ("safety", "plain", "anything that could nip my fingers?"),
    ("safety", "plain", "do I need gloves or glasses on for this?"),
    ("safety", "plain", "is it safe to do this by hand?"),
    ("safety", "plain", "any warnings I should know about?"),
    ("repeat", "plain", "sorry, missed that"),
    ("repeat", "plain", "what was that again?"),
    ("repeat", "plain", "run that by me again"),
    ("repeat", "plain", "eh? one more time"),
    ("request_check", "part", "robot, give the {part} a once-over"),
    ("request_check", "part", "can the robot take a peek at the {part}"),
    ("request_check", "part", "get the robot to have a look at my {part}"),
    ("request_check", "plain", "can you get that checked?"),
    ("troubleshooting", "problem", "{problem}, what's the fix?"),
    ("troubleshooting", "problem", "bit of a problem, {problem}"),
    ("troubleshooting", "problem", "I'm stuck here, {problem}"),
    ("troubleshooting", "problem", "{problem}, can you help me out?"),
    ("confirm", "part", "{part}'s {pp}"),
    ("confirm", "part", "I reckon the {part} is {pp} now"),
    ("confirm", "part", "the {part} is {pp}, can we move on?"),
    ("confirm", "step", "that's step {n} sorted"),
    ("confirm", "context", "yeah it's in"),
    ("confirm", "claim", "all good, {claim}"),
    ("correct", "part", "I've {pp} the {part} wrong"),
    ("correct", "part", "{part}'s not {pp} right"),
    ("correct", "part", "I think I've got the {part} on the wrong way"),
    ("correct", "part", "the {part} is {pp} but it's not all the way down"),
    ("correct", "context", "nah, not really"),
    ("correct", "cf", "nope, I've got {cf}"),
    ("removal", "part", "took the {part} out again"),
    ("removal", "part", "I've had the {part} off again"),
    ("removal", "part", "I've just pulled the {part} back out"),
    ("removal", "part", "the {part}'s come out again"),
    ("removal", "part", "I had to take the {part} back off, it was wrong"),
    ("removal", "part", "I've taken the {part} off to redo it"),
    ("claim_status", "part", "is the {part} {pp} or not?"),
    ("claim_status", "part", "I can't tell if the {part} is {pp}, can you?"),
    ("claim_status", "part", "I think the {part} is {pp}, is it?"),
    ("claim_status", "part", "has the {part} gone in alright?"),
    ("claim_status", "context", "is that in right?"),
    ("claim_status", "context", "have I done that ok?"),
    ("unknown", "plain", "what time's my break?"),
    ("unknown", "plain", "book me a day off next week"),
    ("unknown", "plain", "who's parked in my spot?"),
    ("unknown", "plain", "can you order in more coffee for the canteen?"),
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
    ],
    "heldout": ["actually, ", "yeah so ", "right so ", "ah, ", "just quickly, "],
}  # fmt: skip
