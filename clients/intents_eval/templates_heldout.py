"""Held-out operator phrasings for the intent evaluation, written on 2026-12-15.

These templates were written for the held-out split without reading or running the parser (nothing under
``assistant/`` was opened) and without reading the earlier template lists (``templates_dev`` and the lists in
``templates`` below its docstring). The only sources were the placeholder filling in
:mod:`clients.intents_eval.paraphrases`, the docstring of :mod:`clients.intents_eval.templates`, and the two
task KBs (gearbox, bearing_block) for the part names, claim texts, problems and counterfactuals.

Voices, on purpose different from the British-colloquial style of earlier lists: terse American shop-floor
speech, non-native English speakers (odd word order, "it is put already?"), polite and formal requests,
people thinking aloud and correcting themselves ("the, uh, no wait"), indirect requests ("I'm not seeing
where this goes") and run-on sentences. A few templates carry a recogniser-like misspelling or dropped
word (three in all), never inside a placeholder.
"""

from __future__ import annotations

from typing import Final

__all__ = ["HELDOUT_FILLERS", "HELDOUT_TEMPLATES"]

HELDOUT_TEMPLATES: Final[list[tuple[str, str, str]]] = [
    # part_query: what a part is / which part they hold
    ("part_query", "plain", "What part is this one in my hand?"),
    ("part_query", "plain", "I'm holding something here and I have no clue what it is."),
    ("part_query", "plain", "Could you please tell me which part I am looking at?"),
    ("part_query", "plain", "This piece, what is it called?"),
    ("part_query", "part", "What's the {part} for, what does it do?"),
    ("part_query", "part", "How do I recognize the {part}, what does it look like?"),
    ("part_query", "part", "Sorry, the {part}, what is that exactly?"),
    # where_part: where a named part goes
    ("where_part", "part", "Where does the {part} go?"),
    ("where_part", "part", "I'm not seeing where the {part} is supposed to mount."),
    ("where_part", "part", "The {part}, where I must put it?"),
    ("where_part", "part", "Could you please tell me where the {part} is installed?"),
    (
        "where_part",
        "part",
        "Okay so I got the {part} here and I'm looking at the fixture and I can't figure out where it goes on there.",
    ),
    ("where_part", "part", "Where does the, uh, no wait, where does the {part} sit?"),
    # next_step: what to do next
    ("next_step", "plain", "What's next?"),
    ("next_step", "plain", "Alright, what now?"),
    ("next_step", "plain", "Could you please tell me the next step?"),
    ("next_step", "plain", "And after this one, I do what?"),
    ("next_step", "plain", "So I'm standing here with my hands full, what's the next thing I gotta do?"),
    ("next_step", "plain", "What's the nex step?"),
    # current_step: which step they are on now
    ("current_step", "plain", "Which step am I on?"),
    ("current_step", "plain", "Sorry, I lost track, what step are we at right now?"),
    ("current_step", "plain", "Could you remind me which step this is, please?"),
    ("current_step", "plain", "The step now, it is which number?"),
    ("current_step", "plain", "Where am I at in the procedure?"),
    ("current_step", "plain", "What am I supposed to be working on at the moment, which step is it?"),
    # why_not: why the assistant has not moved on
    ("why_not", "plain", "Why haven't you moved on yet?"),
    ("why_not", "plain", "How come you're not accepting that step?"),
    ("why_not", "plain", "Why you don't go to the next step? I did it already."),
    ("why_not", "plain", "Could you explain why the step hasn't been marked as done?"),
    ("why_not", "plain", "What's holding it up, why is it still stuck on this one?"),
    ("why_not", "plain", "It's not, uh, why isn't it going forward?"),
    # history: what has been done so far
    ("history", "plain", "What have I done so far?"),
    ("history", "plain", "How far along am I?"),
    ("history", "plain", "Could you please give me a summary of the steps completed so far?"),
    ("history", "plain", "Which steps are finished already?"),
    ("history", "plain", "Give me a rundown, what's done and what's left."),
    ("history", "plain", "So far, what we have done, can you say?"),
    # tools: what tool the current step needs
    ("tools", "plain", "What tool do I need for this?"),
    ("tools", "plain", "Do I need a wrench or something for this step?"),
    ("tools", "plain", "Could you tell me which tools are required here, please?"),
    ("tools", "plain", "Which tool for this one?"),
    (
        "tools",
        "plain",
        "I only got my hands right now, is that enough or do I need like a mallet or a press for this?",
    ),
    ("tools", "plain", "For this step, the tool is what?"),
    # safety: precautions / hazards / protective gear
    ("safety", "plain", "Anything I should be carefull about here?"),
    ("safety", "plain", "Do I need gloves or glasses for this step?"),
    ("safety", "plain", "Could you please tell me the safety precautions for this step?"),
    ("safety", "plain", "Is this step dangerous, can I pinch my fingers?"),
    ("safety", "plain", "Safety-wise, what do I watch out for?"),
    ("safety", "plain", "For this one, is there some hazard I must know?"),
    # repeat: say the last answer again
    ("repeat", "plain", "Say again?"),
    ("repeat", "plain", "Sorry, I didn't catch that."),
    ("repeat", "plain", "Could you repeat that, please?"),
    ("repeat", "plain", "Come again? The compressor kicked on, I missed it."),
    ("repeat", "plain", "What did you just say?"),
    ("repeat", "plain", "One more time, please, I did not hear."),
    # request_check: ask for a camera check of a part or of the work
    ("request_check", "part", "Check the {part} for me."),
    ("request_check", "part", "Can you have the camera take a look at the {part}?"),
    ("request_check", "part", "Could you please verify the {part}?"),
    ("request_check", "plain", "Can you check my work?"),
    ("request_check", "plain", "Run a check on this, would you?"),
    ("request_check", "plain", "Please, you look with the camera and inspect it."),
    # troubleshooting: a described problem
    ("troubleshooting", "problem", "I've got a problem, {problem}."),
    ("troubleshooting", "problem", "Hey, {problem}, what do I do?"),
    ("troubleshooting", "problem", "Excuse me, {problem}. How should I fix this?"),
    ("troubleshooting", "problem", "So, um, {problem} and I don't know why, any ideas?"),
    ("troubleshooting", "problem", "Help me out here, {problem}."),
    ("troubleshooting", "problem", "I'm trying and trying but {problem}, what am I doing wrong?"),
    # confirm: a step or claim is done correctly
    ("confirm", "part", "The {part} is {pp}."),
    ("confirm", "part", "Okay I {past} the {part}, it's good."),
    ("confirm", "claim", "I would like to confirm that {claim}."),
    ("confirm", "step", "Step {n} is finished."),
    ("confirm", "step", "Okay, that's, uh, step {n} done."),
    ("confirm", "context", "Yes, that's done."),
    ("confirm", "context", "Yep, it is {pp}, all good."),
    # correct: something is not right
    ("correct", "part", "The {part} is not {pp} right."),
    ("correct", "part", "Hold on, the {part} went on the wrong way."),
    ("correct", "part", "No wait, the {part}, it is in the wrong place."),
    ("correct", "context", "No, it's not."),
    ("correct", "context", "Nope, it's not {pp}, not properly."),
    ("correct", "cf", "Looks like {cf}."),
    ("correct", "cf", "Hmm no, that's wrong: {cf}."),
    # removal: a part was taken off / came out
    ("removal", "part", "I took the {part} off."),
    ("removal", "part", "The {part} came out again."),
    ("removal", "part", "I removed the {part}, had to."),
    ("removal", "part", "Dang, the {part} fell of."),
    ("removal", "part", "The {part}, I take it out again, it is out now."),
    ("removal", "part", "So I pulled the, uh, the {part} back out."),
    # claim_status: asking whether something is done / right
    ("claim_status", "part", "Is the {part} {pp} correctly?"),
    ("claim_status", "part", "The {part} is {pp} now, yes?"),
    ("claim_status", "part", "Did I {verb} the {part} right?"),
    ("claim_status", "part", "The {part}, it is {pp} already?"),
    ("claim_status", "context", "Is that okay now?"),
    ("claim_status", "context", "So is it done or not?"),
    ("claim_status", "context", "Is it {pp} properly now?"),
    # unknown: off-topic talk not meant for the assistant
    ("unknown", "plain", "Hey Mike, you going to lunch at noon?"),
    ("unknown", "plain", "Man, it's freezing in here today."),
    ("unknown", "plain", "Did you see the game last night?"),
    ("unknown", "plain", "I gotta call my wife back after shift."),
    ("unknown", "plain", "Who moved my coffee cup?"),
    ("unknown", "plain", "The forklift is blocking the aisle again, somebody move it."),
]

HELDOUT_FILLERS: Final[list[str]] = [
    "okay robot, ",
    "hey assistant, ",
    "alright so ",
    "excuse me, ",
    "so, uh, ",
]  # "um, " and "listen, " were written too, but the dev split already had them
