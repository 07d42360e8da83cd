"""Scoring a live session's timelines against the simulator's per-frame truth (DESIGN.md §12).

Pure functions over plain timelines, so every rule is unit-tested on hand-made inputs; reading a
trace and a session folder into these timelines lives in ``live_trace.py``.

Inputs, all on the session clock (seconds from the first frame):

* :class:`TruthFrame` per rendered frame: each step claim's true state (``supported`` or
  ``contradicted``: not true) and the state observable from that frame (the truth when the frame
  decides every clause of the claim, ``insufficient`` otherwise), plus the parts being carried;
* :class:`ShownState` events: what the assistant showed for a claim from time ``t`` on (a claim
  never shown is ``insufficient``);
* :class:`ProposalEvent`: the step proposed from ``t`` on; :class:`Utterance`: a response with the
  claims it stated and, for part queries, the part it named.

Metrics (choices where the issue leaves room are written here and tested):

* ``false_support`` = claim-frames shown supported while not true / claim-frames not true;
  ``false_contradiction`` = shown contradicted while true / claim-frames true;
* ``observable_agreement`` = claim-frames whose shown state equals the observable state / all
  claim-frames;
* ``true_step_changes_per_min``: the true step is the first step in KB order with a claim that is
  not true; ``proposal_changes_per_min`` counts changes of the proposed step (the first proposal is
  not a change); both divided by the session length in minutes;
* ``state_latency_s``: for every true change of a claim, the clock starts when the new truth first
  becomes *observable* (a change nobody can see cannot be shown; such changes are counted as
  ``unobservable_changes``) and stops when the shown state first equals the new truth; a change
  still not shown when the truth changes again or the session ends is a ``missed_change`` and is
  left out of the percentiles (counted);
* ``confusion``: claim-frames counted by (observable state, shown state), per claim and pooled, so
  a report can say where agreement is lost (a claim the frame decides but shown "can't tell" is a
  different fault from one shown decided while the frame cannot tell);
* ``false_assertions``: responses (other than confirmation requests) that state a claim supported
  while it is not true, or contradicted while it is true, at the moment they are sent;
* ``identity_accuracy``: of the part-query answers that name one part, the fraction naming a part
  that was being carried (or, when nothing was carried, a part the truth lists among the loose parts
  in view); hedged answers name no part and are counted apart (``identity_hedged``). None when no
  answer named a part;
* ``identity_probe_carrying`` / ``identity_probe_idle``: the same rule for the part query asked
  after *every* frame (``identity_probe``; the operator asks too rarely to compare answers), over
  the frames with a carry and those without (named answers; frames and named counts beside).
"""

from __future__ import annotations

import bisect
import itertools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "STATES",
    "ClaimTruth",
    "ProposalEvent",
    "SessionScore",
    "ShownState",
    "TruthFrame",
    "Utterance",
    "pool_scores",
    "score_session",
    "shown_at",
    "true_step",
]

STATES = ("supported", "contradicted", "insufficient")


@dataclass(frozen=True, slots=True)
class ClaimTruth:
    truth: str  # supported | contradicted
    observable: str  # supported | contradicted | insufficient


@dataclass(frozen=True, slots=True)
class TruthFrame:
    t: float
    claims: Mapping[str, ClaimTruth]
    carrying: tuple[str, ...] = ()
    loose_in_view: tuple[str, ...] = ()  # parts not installed whose box is in the frame


@dataclass(frozen=True, slots=True)
class ShownState:
    t: float
    claim: str
    state: str


@dataclass(frozen=True, slots=True)
class ProposalEvent:
    t: float
    step: str


@dataclass(frozen=True, slots=True)
class Utterance:
    """One response of the assistant, with what the operator said before it (if anything)."""

    t: float
    text: str
    kind: str
    heard: str | None = None
    intent: str | None = None
    stated: Mapping[str, str] = field(default_factory=dict)  # claim -> state the response states
    named_part: str | None = None  # part a part-query answer names (None: hedged or not a part query)


@dataclass
class SessionScore:
    name: str
    duration_s: float
    claim_frames: int
    not_true_frames: int
    true_frames: int
    false_support_frames: int
    false_contradiction_frames: int
    agreeing_frames: int
    proposal_changes: int
    true_step_changes: int
    latencies_s: list[float]
    missed_changes: int
    unobservable_changes: int
    false_assertions: int
    assertions: int
    identity_correct: int
    identity_named: int
    identity_hedged: int
    per_claim_agreement: dict[str, float] = field(default_factory=dict)
    # claim -> (observable, shown) -> claim-frames
    confusion: dict[str, dict[tuple[str, str], int]] = field(default_factory=dict)
    # the part query asked after every frame (``identity_probe``), with and without a carry
    probe_carrying_frames: int = 0
    probe_carrying_named: int = 0
    probe_carrying_correct: int = 0
    probe_idle_frames: int = 0
    probe_idle_named: int = 0
    probe_idle_correct: int = 0

    @property
    def minutes(self) -> float:
        return max(self.duration_s, 1e-9) / 60.0

    def metrics(self) -> dict[str, float | int | None]:
        lat = np.asarray(self.latencies_s, dtype=float)
        return {
            "false_support": _ratio(self.false_support_frames, self.not_true_frames),
            "false_contradiction": _ratio(self.false_contradiction_frames, self.true_frames),
            "observable_agreement": _ratio(self.agreeing_frames, self.claim_frames),
            "proposal_changes_per_min": self.proposal_changes / self.minutes,
            "true_step_changes_per_min": self.true_step_changes / self.minutes,
            "state_latency_p50_s": float(np.percentile(lat, 50)) if lat.size else None,
            "state_latency_p95_s": float(np.percentile(lat, 95)) if lat.size else None,
            "latency_samples": int(lat.size),
            "missed_changes": self.missed_changes,
            "unobservable_changes": self.unobservable_changes,
            "false_assertions": self.false_assertions,
            "assertions": self.assertions,
            "identity_accuracy": _ratio(self.identity_correct, self.identity_named),
            "identity_named": self.identity_named,
            "identity_hedged": self.identity_hedged,
            "identity_probe_carrying": _ratio(self.probe_carrying_correct, self.probe_carrying_named),
            "identity_probe_carrying_named": self.probe_carrying_named,
            "identity_probe_carrying_frames": self.probe_carrying_frames,
            "identity_probe_idle": _ratio(self.probe_idle_correct, self.probe_idle_named),
            "identity_probe_idle_named": self.probe_idle_named,
            "identity_probe_idle_frames": self.probe_idle_frames,
            "claim_frames": self.claim_frames,
            "duration_s": self.duration_s,
        }

    def confusion_pooled(self) -> dict[tuple[str, str], int]:
        """(observable, shown) -> claim-frames over every claim."""
        out: dict[tuple[str, str], int] = {}
        for table in self.confusion.values():
            for key, n in table.items():
                out[key] = out.get(key, 0) + n
        return out

    def confusion_json(self) -> dict[str, dict[str, int]]:
        """The confusion as JSON: claim (and ``all``) -> "observable>shown" -> claim-frames."""
        tables = {**self.confusion, "all": self.confusion_pooled()}
        return {c: {f"{o}>{s}": n for (o, s), n in sorted(t.items())} for c, t in tables.items()}


def _ratio(num: int, den: int) -> float | None:
    return num / den if den else None


def shown_at(
    events: Sequence[ShownState], claims: Iterable[str], times: Sequence[float]
) -> dict[str, list[str]]:
    """The shown state of each claim at each time: the last event at or before it, else insufficient."""
    out: dict[str, list[str]] = {}
    for claim in claims:
        evs = sorted((e for e in events if e.claim == claim), key=lambda e: e.t)
        ts = [e.t for e in evs]
        states = []
        for t in times:
            i = bisect.bisect_right(ts, t + 1e-9) - 1
            states.append(evs[i].state if i >= 0 else "insufficient")
        out[claim] = states
    return out


def true_step(frame: TruthFrame, step_claims: Sequence[tuple[str, Sequence[str]]]) -> str | None:
    """The first step (KB order) with a claim that is not true; None when all are done."""
    for step, claims in step_claims:
        if any(frame.claims[c].truth != "supported" for c in claims if c in frame.claims):
            return step
    return None


def _changes(values: Sequence[object]) -> int:
    return sum(1 for a, b in itertools.pairwise(values) if a != b)


def _latencies(
    times: Sequence[float], truth: Sequence[str], observable: Sequence[str], shown: Sequence[str]
) -> tuple[list[float], int, int]:
    lat: list[float] = []
    missed = unobservable = 0
    n = len(times)
    change_at = [i for i in range(1, n) if truth[i] != truth[i - 1]]
    for k, i in enumerate(change_at):
        end = change_at[k + 1] if k + 1 < len(change_at) else n
        new = truth[i]
        onset = next((j for j in range(i, end) if observable[j] == new), None)
        if onset is None:
            unobservable += 1
            continue
        hit = next((j for j in range(onset, end) if shown[j] == new), None)
        if hit is None:
            missed += 1
        else:
            lat.append(times[hit] - times[onset])
    return lat, missed, unobservable


def _truth_at(frames: Sequence[TruthFrame], t: float) -> TruthFrame:
    ts = [f.t for f in frames]
    i = max(0, bisect.bisect_right(ts, t + 1e-9) - 1)
    return frames[i]


def score_session(
    name: str,
    frames: Sequence[TruthFrame],
    shown: Sequence[ShownState],
    proposals: Sequence[ProposalEvent],
    utterances: Sequence[Utterance],
    step_claims: Sequence[tuple[str, Sequence[str]]],
) -> SessionScore:
    """Score one session (module docstring for every definition)."""
    if not frames:
        raise ValueError(f"{name}: no truth frames")
    times = [f.t for f in frames]
    claims = sorted({c for f in frames for c in f.claims})
    shown_states = shown_at(shown, claims, times)
    duration = times[-1] - times[0] + (times[1] - times[0] if len(times) > 1 else 0.0)
    counts = dict.fromkeys(("cf", "nt", "tr", "fs", "fc", "ag"), 0)
    latencies: list[float] = []
    missed = unobservable = 0
    per_claim: dict[str, float] = {}
    confusion: dict[str, dict[tuple[str, str], int]] = {}
    for c in claims:
        truth = [f.claims[c].truth for f in frames]
        obs = [f.claims[c].observable for f in frames]
        sh = shown_states[c]
        agree = 0
        table: dict[tuple[str, str], int] = {}
        for tr, ob, s in zip(truth, obs, sh, strict=True):
            counts["cf"] += 1
            table[(ob, s)] = table.get((ob, s), 0) + 1
            if tr == "supported":
                counts["tr"] += 1
                counts["fc"] += s == "contradicted"
            else:
                counts["nt"] += 1
                counts["fs"] += s == "supported"
            agree += s == ob
        counts["ag"] += agree
        per_claim[c] = agree / len(truth)
        confusion[c] = table
        lat, m, u = _latencies(times, truth, obs, sh)
        latencies += lat
        missed += m
        unobservable += u
    steps = [true_step(f, step_claims) for f in frames]
    proposed = [p.step for p in sorted(proposals, key=lambda p: p.t)]
    false_assertions = assertions = 0
    id_correct = id_named = id_hedged = 0
    for u in utterances:
        frame = _truth_at(frames, u.t)
        if u.kind != "confirm_request":
            for c, state in u.stated.items():
                if c not in frame.claims or state not in ("supported", "contradicted"):
                    continue
                assertions += 1
                false_assertions += state != frame.claims[c].truth
        if u.intent == "part_query":
            if u.named_part is None:
                id_hedged += 1
                continue
            truth_parts = frame.carrying or frame.loose_in_view
            if not truth_parts:
                continue  # nothing held and nothing loose in view: no truth to score against
            id_named += 1
            id_correct += u.named_part in truth_parts
    return SessionScore(
        name=name,
        duration_s=duration,
        claim_frames=counts["cf"],
        not_true_frames=counts["nt"],
        true_frames=counts["tr"],
        false_support_frames=counts["fs"],
        false_contradiction_frames=counts["fc"],
        agreeing_frames=counts["ag"],
        proposal_changes=_changes(proposed),
        true_step_changes=_changes(steps),
        latencies_s=latencies,
        missed_changes=missed,
        unobservable_changes=unobservable,
        false_assertions=false_assertions,
        assertions=assertions,
        identity_correct=id_correct,
        identity_named=id_named,
        identity_hedged=id_hedged,
        per_claim_agreement=per_claim,
        confusion=confusion,
    )


def pool_scores(scores: Sequence[SessionScore]) -> SessionScore:
    """All sessions as one: frame counts and events summed, latencies concatenated."""
    if not scores:
        raise ValueError("no sessions to pool")
    total = SessionScore(
        name="pooled",
        duration_s=sum(s.duration_s for s in scores),
        claim_frames=0, not_true_frames=0, true_frames=0, false_support_frames=0,
        false_contradiction_frames=0, agreeing_frames=0, proposal_changes=0, true_step_changes=0,
        latencies_s=[], missed_changes=0, unobservable_changes=0, false_assertions=0, assertions=0,
        identity_correct=0, identity_named=0, identity_hedged=0,
    )  # fmt: skip
    for s in scores:
        for name in (
            "claim_frames", "not_true_frames", "true_frames", "false_support_frames",
            "false_contradiction_frames", "agreeing_frames", "proposal_changes", "true_step_changes",
            "missed_changes", "unobservable_changes", "false_assertions", "assertions",
            "identity_correct", "identity_named", "identity_hedged", "probe_carrying_frames",
            "probe_carrying_named", "probe_carrying_correct", "probe_idle_frames", "probe_idle_named",
            "probe_idle_correct",
        ):  # fmt: skip
            setattr(total, name, getattr(total, name) + getattr(s, name))
        total.latencies_s = total.latencies_s + list(s.latencies_s)
        for claim, table in s.confusion.items():
            into = total.confusion.setdefault(claim, {})
            for key, n in table.items():
                into[key] = into.get(key, 0) + n
    return total
