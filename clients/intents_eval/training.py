"""Train the intent classifier's head on the dev paraphrases (never the held-out split).

``train_head(kbs, encoder, config)`` generates the dev split of every KB for ``config.seeds``, takes
each utterance's embedding and the parser's sentence cues (:meth:`IntentParser.sentence_cues`), and
fits a multinomial logistic regression (scikit-learn, L2, ``C``). ``inspect-assist intents train``
writes the result where the service finds it.

Choices and where they came from: ``C=10`` and ``cue_weight=0.3`` were picked on the fifth list of
phrasings while it was still held out (head trained on the lists before it; cue weight 0 / 0.3 / 0.6
/ 1.0 gave intent accuracy 0.874 / 0.907 / 0.879 / 0.876 on the gearbox KB, 0.882 / 0.885 / 0.876
/ 0.866 on bearing_block); that list is dev now and part of the training data.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from assistant.speech.intents import IntentParser
from assistant.speech.intents.classifier import IntentHead, SentenceEncoder
from clients.intents_eval.paraphrases import Case, generate
from kb import TaskKB

__all__ = ["HeadTrainingConfig", "train_head"]


@dataclass(frozen=True, slots=True)
class HeadTrainingConfig:
    seeds: tuple[int, ...] = (0, 1, 2)
    c: float = 10.0  # inverse L2 strength of the logistic regression
    cue_weight: float = 0.3
    max_iter: int = 3000

    def __post_init__(self) -> None:
        if not self.seeds:
            raise ValueError("seeds must not be empty")
        if self.c <= 0 or self.cue_weight < 0 or self.max_iter < 1:
            raise ValueError("c must be > 0, cue_weight >= 0 and max_iter >= 1")


def _dev_cases(kbs: Sequence[TaskKB], seeds: Sequence[int]) -> list[tuple[TaskKB, Case]]:
    return [(kb, case) for kb in kbs for seed in seeds for case in generate(kb, "dev", seed)]


def train_head(
    kbs: Sequence[TaskKB], encoder: SentenceEncoder, config: HeadTrainingConfig | None = None
) -> IntentHead:
    """A head fitted on the dev paraphrases of ``kbs``; its sidecar says what it was trained on."""
    from sklearn.linear_model import LogisticRegression

    cfg = config or HeadTrainingConfig()
    if not kbs:
        raise ValueError("no KB to train on")
    start = time.perf_counter()
    pairs = _dev_cases(kbs, cfg.seeds)
    parsers = {kb.task: IntentParser(kb) for kb in kbs}
    texts = [case.text for _, case in pairs]
    cues = np.stack([parsers[kb.task].sentence_cues(case.text) for kb, case in pairs])
    x = np.hstack([encoder.encode(texts), cfg.cue_weight * cues])
    y = np.array([case.intent for _, case in pairs])
    model = LogisticRegression(C=cfg.c, max_iter=cfg.max_iter).fit(x, y)
    train_acc = float((model.predict(x) == y).mean())
    classes = tuple(str(c) for c in model.classes_)
    info = {
        "trained_on": "dev paraphrases (clients.intents_eval, split 'dev')",
        "tasks": [kb.task for kb in kbs],
        "seeds": list(cfg.seeds),
        "utterances": len(pairs),
        "per_class": dict(sorted(Counter(y.tolist()).items())),
        "c": cfg.c,
        "train_accuracy": round(train_acc, 4),
        "fit_seconds": round(time.perf_counter() - start, 2),
    }
    return IntentHead(
        classes,
        model.coef_.astype(np.float32),
        model.intercept_.astype(np.float32),
        cfg.cue_weight,
        encoder.name,
        info,
    )
