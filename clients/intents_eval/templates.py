"""Operator phrasings for the paraphrase set, written apart from the parser's keyword lists.

These templates are written from how operators talk at a fixture, not from the parser: this module
imports nothing (in particular not ``assistant.speech.intents.vocabulary``), and a test checks that
the generator and the template modules never import the parser's package. Each intent has two disjoint template lists:

* ``dev`` - the phrasings the parser may be tuned on (:mod:`clients.intents_eval.templates_dev`);
* ``heldout`` - the phrasings the reported figures come from; the parser was not tuned on them
  (:mod:`clients.intents_eval.templates_heldout`).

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
(``_FOURTH_HELDOUT``). A fifth list and lead-ins were written after that, again without reading or
running the parser and in a different voice than the fourth, and scored once: intent 0.783 / 0.771,
slots 0.845 / 0.848. Rules tuned on each list kept reaching about 0.8 on the next one, so the parser
got a learned second opinion on the intent name (:mod:`assistant.speech.intents.classifier`); its
settings were chosen on the fifth list (with the classifier: intent 0.897 / 0.849, slots 0.966 /
0.983), which was then folded into dev (``_FIFTH_HELDOUT``, with its lead-ins) and into the
classifier's training data. The present held-out list (:mod:`clients.intents_eval.templates_heldout`)
was written after that by someone who read neither the parser, nor the classifier, nor any earlier
list, in other voices again (its docstring says which), and scored once (figures in the README).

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
from clients.intents_eval.templates_heldout import HELDOUT_FILLERS, HELDOUT_TEMPLATES

__all__ = ["FILLERS", "TEMPLATES", "Template"]

Template = tuple[str, str, str]  # (label, mode, text)

TEMPLATES: Final[dict[str, list[Template]]] = {
    "dev": DEV_TEMPLATES,
    "heldout": HELDOUT_TEMPLATES,
}

# Lead-ins people add before a sentence; one list per split as well.
FILLERS: Final[dict[str, list[str]]] = {
    "dev": [
        "okay, ", "um, ", "so ", "right, then, ", "hey, ", "alright, ", "uh, ", "well, ", "listen, ",
        "ok so ", "er, ", "okay so ", "hmm, ", "look, ", "now then, ",
        "erm, ", "so then, ", "oh, ", "ok, ", "hang on, ",  # the third held-out list's, folded in
        "actually, ", "yeah so ", "right so ", "ah, ", "just quickly, ",  # the fourth's
        "so yeah, ", "yeah, ", "ey up, ", "mate, ", "go on then, ",  # the fifth's
    ],
    "heldout": HELDOUT_FILLERS,
}  # fmt: skip
