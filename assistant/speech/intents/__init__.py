"""Intent parsing of operator utterances, with a vocabulary taken from the task KB.

* :mod:`~assistant.speech.intents.parser` — the rules mapping an utterance onto the task (KB words, ask-back);
* :mod:`~assistant.speech.intents.sentence` — the utterance's form: sentence type, polarity, hedges;
* :mod:`~assistant.speech.intents.classifier` — a learned second opinion on the intent name;
* :mod:`~assistant.speech.intents.kb_terms` — the task's words from the KB, matched fuzzily;
* :mod:`~assistant.speech.intents.vocabulary` — the parser's plain-English keywords and patterns;
* :mod:`~assistant.speech.intents.types` — :class:`Intent`, :class:`IntentContext`, the config.
"""

from assistant.speech.intents.classifier import (
    IntentClassifier,
    IntentClassifierError,
    IntentHead,
    MiniLMEncoder,
    shipped_head_path,
)
from assistant.speech.intents.parser import IntentParser
from assistant.speech.intents.sentence import polarity
from assistant.speech.intents.text import normalize
from assistant.speech.intents.types import (
    INTENT_NAMES,
    Intent,
    IntentContext,
    IntentParserConfig,
    IntentSlots,
    as_context,
)

__all__ = [
    "INTENT_NAMES",
    "Intent",
    "IntentClassifier",
    "IntentClassifierError",
    "IntentContext",
    "IntentHead",
    "IntentParser",
    "IntentParserConfig",
    "IntentSlots",
    "MiniLMEncoder",
    "as_context",
    "normalize",
    "polarity",
    "shipped_head_path",
]
