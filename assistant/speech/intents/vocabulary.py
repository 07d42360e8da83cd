"""The parser's English: keyword sets and intent patterns (plain operator language, no task words).

Task words (part names, synonyms, claim and step wording, troubleshooting problems) come from the KB
at run time (:mod:`assistant.speech.intents.kb_terms`); this module only holds how people say
"yes", "no", "wrong", "I took it out", "I think" or "where", so a second task needs no edit here.

Patterns: each intent has alternatives; an alternative is a space-separated list of groups that must
all be present, and ``a|b`` are alternatives within a group.
"""

from __future__ import annotations

__all__ = [
    "AFFIRM_FIRST",
    "AFFIRM_PHRASES",
    "AFFIRM_STRONG",
    "AFFIRM_WEAK",
    "AUX_QUESTION",
    "CONTRACTIONS",
    "DISCOURSE_SO",
    "FILLERS",
    "GENERIC_STATE",
    "HEDGE_PHRASES",
    "HELP_WORDS",
    "LEAD_PHRASES",
    "MANNER_NEGATIVE",
    "MANNER_NEGATIVE_PHRASES",
    "MANNER_POSITIVE",
    "MODAL_NEGATION",
    "NEGATE_FIRST",
    "NEGATION",
    "NUMBERS",
    "ORDINALS",
    "PATTERNS",
    "POSITIVE_NEGATIONS",
    "REMOVAL_PARTICLES",
    "REMOVAL_PHRASES",
    "REMOVAL_VERBS",
    "REMOVAL_WORDS",
    "STATE_WORDS",
    "STATUS_QUESTION",
    "STOPWORDS",
    "UNCERTAIN_PHRASES",
    "WH_QUESTION",
]


def _words(text: str) -> frozenset[str]:
    return frozenset(text.split())


NUMBERS = tuple(
    [
        "zero",
        "one",
        "two",
        "three",
        "four",
        "five",
        "six",
        "seven",
        "eight",
        "nine",
        "ten",
        "eleven",
        "twelve",
        "thirteen",
        "fourteen",
        "fifteen",
        "sixteen",
        "seventeen",
        "eighteen",
        "nineteen",
        "twenty",
    ]
)
ORDINALS = {
    "first": 1,
    "second": 2,
    "third": 3,
    "fourth": 4,
    "fifth": 5,
    "sixth": 6,
    "seventh": 7,
    "eighth": 8,
    "ninth": 9,
    "tenth": 10,
    "last": -1,
}
CONTRACTIONS = {
    "won't": "will not",
    "can't": "can not",
    "cannot": "can not",
    "shan't": "shall not",
    "ain't": "is not",
    "n't": " not",
    "'s": " is",
    "'re": " are",
    "'m": " am",
    "'ve": " have",
    "'ll": " will",
    "'d": " would",
}

# -- sentence types ------------------------------------------------------------------------------
WH_QUESTION = _words("what which where why how when who whose")
AUX_QUESTION = _words("is are was were do does did can could should would will may shall has have am tell")
# Yes/no questions about a state: "is it seated?", "did I put it in right?" (not "should I ...?").
STATUS_QUESTION = _words("is are was were did has have does am")
AFFIRM_STRONG = _words(
    "yes yeah yep yup ya yea correct sure done affirmative confirmed confirm finished exactly indeed "
    "absolutely"
)
# Said alone they answer yes; before more words they are fillers ("okay, what is next?").
AFFIRM_WEAK = _words("okay ok alright right fine good great perfect")
AFFIRM_FIRST = AFFIRM_STRONG | AFFIRM_WEAK
AFFIRM_PHRASES = ("that is right", "that is correct", "that is true", "you got it", "that is it")
# Leading words that carry nothing: stripped before any rule ("um, so, where does it go?").
FILLERS = _words("um uh er erm hmm hey so well listen oh ah actually basically anyway")
# Leading phrases that only hold the floor ("hang on, where does it go?"): stripped like fillers.
# Why: "on" in "hang on" is also a state word ("the cover is on"), so left in they read as a label.
LEAD_PHRASES = ("hang on", "hold on", "wait a second", "wait a sec", "wait a minute", "one second", "one sec",
                "just a second", "just a sec", "just a minute", "just quickly", "quick question",
                "real quick")  # fmt: skip
# A yes-word followed by "so" opens a sentence, it does not answer: "yeah so the gear will not slide on".
DISCOURSE_SO = frozenset({"so", "then"})
NEGATE_FIRST = _words("no nope nah wrong incorrect negative nay")

# -- polarity -------------------------------------------------------------------------------------
NEGATION = _words("not no never nor")
# Words that say the state is wrong, whatever the verb: "installed wrong", "put it in incorrectly".
MANNER_NEGATIVE = _words(
    "wrong wrongly incorrect incorrectly improper improperly badly crooked crookedly tilted tilting "
    "skewed askew loose misaligned misplaced backwards backward reversed sideways halfway "
    "partially partly wonky uneven unevenly upside"
)
MANNER_NEGATIVE_PHRASES = (
    "too high",
    "too low",
    "too far",
    "at an angle",
    "sticking out",
    "sticks out",
    "sits high",
    "sitting high",
    "sits proud",
    "not flush",
    "messed up",
    "screwed up",
    "mixed up",
    "botched",
    "got it wrong",
)
# "right", "properly" after a negation: "not seated right" (the negation carries the polarity).
MANNER_POSITIVE = _words("right properly correctly fully completely all way good fine flush straight")
# A negated modal or process verb describes a problem, not a state: "it will not slide on".
MODAL_NEGATION = _words("will would can could does do did")
# Double negatives that read positive: "nothing wrong", "not wrong".
POSITIVE_NEGATIONS = ("nothing wrong", "not wrong", "no problem", "no problems", "not loose")

# Words that make a statement a request for help with a known problem, not a report of a state.
HELP_WORDS = _words("help problem trouble issue")

# -- removal ------------------------------------------------------------------------------------
REMOVAL_WORDS = _words(
    "removed remove removing uninstalled uninstall unmounted detached detach undid undone unscrewed "
    "dismantled disassembled unseated unplugged extracted"
)
REMOVAL_VERBS = _words(
    "took take taken taking pulled pull pulling lifted lift lifting got get getting came come "
    "fell fall popped pop slipped slid knocked yanked had"
)
REMOVAL_PARTICLES = _words("out off away")
# Particles that mean "not in place" on their own: "the cover is off again".
REMOVAL_PHRASES = ("is off", "are off", "is out", "are out", "off again", "out again", "back off", "back out",
                   "come out", "come off", "came out", "came off", "popped out", "popped off")  # fmt: skip

# -- hedges ---------------------------------------------------------------------------------------
HEDGE_PHRASES = (
    "i think",
    "i guess",
    "i believe",
    "i suppose",
    "i reckon",
    "probably",
    "maybe",
    "perhaps",
    "i would say",
    "kind of",
    "sort of",
    "seems",
    "looks like",
    "should be",
    "might",
    "hopefully",
)
# Uncertainty about the state itself: not a label, a question about it.
UNCERTAIN_PHRASES = (
    "not sure",
    "can not tell",
    "can not see if",
    "can not see whether",
    "am not certain",
    "unsure",
    "do not know if",
    "do not know whether",
    "wonder if",
    "wonder whether",
    "no idea if",
)

# -- claim state words --------------------------------------------------------------------------
STATE_WORDS = _words(
    "in on seated inserted placed installed mounted fitted done finished there down attached "
    "complete completed ready flush tight home closed fixed assembled positioned aligned secured "
    "inside put set sitting sits seat insert place install mount fit attach pressed pushed slid "
    "slotted dropped lowered seating sat sorted"
)
GENERIC_STATE = _words(
    "in on there down done finished complete completed ready home inside put set pressed pushed "
    "dropped lowered"
)
STOPWORDS = _words(
    "the a an it is are of to on in and with that this its yes no i my me you so now yet be has have "
    "been was all way"
)

PATTERNS: dict[str, tuple[str, ...]] = {
    "request_check": (
        "robot",
        "check|inspect|verify|examine it|this|that|the|for|again|please|whether|if",
        "double check|checked",
        "get|have checked|inspected|looked_at",
        "have|take look",
        "second opinion",
    ),
    "repeat": (
        "repeat",
        "by_me_again|past_me_again",
        "say again",
        "said again",
        "pardon",
        "come_again",
        "what did you say",
        "what was that",
        "sorry what",
        "one more time",
        "once more",
        "did not catch|hear",
        "missed that",
    ),
    "why_not": (
        "why",
        "missing",
        "stuck",
        "not moving|progressing|advancing|continuing|proceeding|updating|changing",
        "what wrong",
        "holding_me_up|holding_me_back|holding_us_up|holding_us_back|holding_it_up|holding_things_up|holding_everything_up",
        "how_come",
        "not go|move forward|forwards|ahead|on",
        "waiting_on|waiting_for",
        "not going on",
        "what blocking|waiting|stopping|preventing|keeping",
    ),
    "safety": (
        "careful",
        "safety|safe|danger|dangerous|hazard|hazards|hurt|injury|injure|risk|risks|caution|precaution|precautions",
        "warning|warnings|gloves|goggles|glasses|ppe|fingers|finger|nip|pinch|trap",
        "watch out",
        "look out",
        "safely",
    ),
    "tools_strong": (
        "tool|tools|equipment|instrument|instruments|kit",
        "have_in_hand|have_ready",
        "spanner|wrench|mallet|hammer|screwdriver|pliers|press|allen|hex|key|torque|driver|grease",
    ),
    "history": (
        "so far",
        "history",
        "what done|finished|completed",
        "progress",
        "how far",
        "already done",
        "which steps done|finished|completed",
        "steps finished|completed|done",
        "recap",
        "summary",
        "how_many_steps|how_many_ones",
        "got_through|ticked_off|gone_through|worked_through",
    ),
    "next_step": (
        "next",
        "what now",
        "what then",
        "then what",
        "after that|this",
        "what do now",
        "first",
        "begin|start",
        "what should do",
        "what comes",
        "how continue|proceed",
        "move on",
        "go from here",
        "and then",
        "carry on",
        "coming_up|comes_next|is_after|after_that",
        "crack_on|get_on",
    ),
    "current_strong": (
        "supposed doing",
        "what am doing",
        "doing right now",
        "what working on",
        "what am on",
        "step_right_now|step_now",
        "which|what part|stage|point|bit procedure|assembly|process|job|build",
        "where_are_we step|steps|procedure|process|assembly|build|job|sequence|list",
        "what_step_we|what_step_are_we|which_step_we|what_number_step",
        "meant_to_be_doing|supposed_to_be_doing",
    ),
    "history_strong": ("what have done|finished|completed", "up to now", "how much done"),
    "next_strong": ("now what", "what now", "what next", "following step"),
    "current_step": ("step", "where_am", "what doing", "current", "which stage|phase", "what working on"),
    "tools_weak": ("what need", "what use", "need something|anything"),
    "where_part": ("where", "what goes|go", "which|what spot|place|position|location|way"),
    "part_query": (
        "what|which part|piece|thing|this|holding|that|component|one|item|bit",
        "identify|explain|describe",
        "tell about",
        "what called",
        "name this|of",
        "recognise|recognize",
        "pick|picked up",
        "in hand",
        "looking at",
        "info|information|details on|about",
    ),
    "trouble_cue": (
        "not slide|fit|go|move|turn|mesh|line|sit|close|stay|work|seat|budge|drop",
        "stuck|jammed|problem|rocks|wobbles|tilts|struggling|trouble",
        "does not",
        "will not",
        "can not",
    ),
}
