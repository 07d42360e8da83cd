"""Past-only temporal filtering: the posterior filter of Eq. conditional_rule and live score smoothing.

Three-state posterior (the paper leaves p_t open; this is our definition). We read g+ and g- as two
soft, separately estimated beliefs — "the evidence shows the claim" and "the evidence shows its
negation" — and combine them as independent events:

    p_sup = g+ (1 - g-),   p_con = g- (1 - g+),   p_ins = (1 - g+)(1 - g-) + g+ g-

so p sums to one, p_sup is high only when support is shown *and* contradiction is not, and both
"nothing is visible" and "the cues conflict" are mass on insufficient (the verifier should abstain
in both cases).

Filter: p̄_t = xi p̄_{t-1} + (1 - xi) p_t, initialised by the first observation of each key (a claim
within one video/sequence); xi = 0 gives frame-wise decisions. Decision (contradiction first): d
needs p̄^d >= theta_d and p̄^d >= max_{d' != d} p̄^{d'} + delta, else insufficient.

:class:`ScoreSmoother` is the live preset's EMA over (g+, g-) with the same convention.
:class:`StateDebouncer` (claim-state hysteresis) and :class:`StepHysteresis` (proposal hysteresis)
hold a shown state until a new one has been decided on several consecutive frames.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Generic, TypeVar

import numpy as np

from assistant.reasoning.states import ClaimState

_T = TypeVar("_T", bound=Hashable)

__all__ = [
    "PosteriorFilter",
    "ScoreSmoother",
    "StateDebouncer",
    "StepHysteresis",
    "SwitchHysteresis",
    "decide_posterior",
    "decide_posteriors",
    "filter_posteriors",
    "posterior",
    "posteriors",
]

SUP, CON, INS = 0, 1, 2  # column order of posterior arrays


def posterior(g_plus: float, g_minus: float) -> tuple[float, float, float]:
    """(p_sup, p_con, p_ins) from support and contradiction (module docstring)."""
    p_sup = g_plus * (1.0 - g_minus)
    p_con = g_minus * (1.0 - g_plus)
    return p_sup, p_con, max(0.0, 1.0 - p_sup - p_con)


def posteriors(g_plus: np.ndarray, g_minus: np.ndarray) -> np.ndarray:
    """Vectorised :func:`posterior`: shape (n, 3) in the order sup, con, ins."""
    g_plus = np.asarray(g_plus, dtype=float)
    g_minus = np.asarray(g_minus, dtype=float)
    p = np.empty((g_plus.shape[0], 3))
    p[:, SUP] = g_plus * (1.0 - g_minus)
    p[:, CON] = g_minus * (1.0 - g_plus)
    p[:, INS] = np.clip(1.0 - p[:, SUP] - p[:, CON], 0.0, 1.0)
    return p


def decide_posterior(
    p: tuple[float, float, float], theta_support: float, theta_contradiction: float, delta: float
) -> ClaimState:
    """Eq. conditional_rule, contradiction checked first."""
    p_sup, p_con, p_ins = p
    if p_con >= theta_contradiction and p_con >= max(p_sup, p_ins) + delta:
        return ClaimState.CONTRADICTED
    if p_sup >= theta_support and p_sup >= max(p_con, p_ins) + delta:
        return ClaimState.SUPPORTED
    return ClaimState.INSUFFICIENT


def decide_posteriors(
    p: np.ndarray, theta_support: float, theta_contradiction: float, delta: float
) -> np.ndarray:
    """Vectorised :func:`decide_posterior`: returns int codes SUP=0, CON=1, INS=2."""
    p_sup, p_con, p_ins = p[:, SUP], p[:, CON], p[:, INS]
    con = (p_con >= theta_contradiction) & (p_con >= np.maximum(p_sup, p_ins) + delta)
    sup = (p_sup >= theta_support) & (p_sup >= np.maximum(p_con, p_ins) + delta)
    out = np.full(p.shape[0], INS, dtype=np.int8)
    out[sup] = SUP
    out[con] = CON  # contradiction first: it wins where both would hold
    return out


def filter_posteriors(p: np.ndarray, keys: np.ndarray, xi: float) -> np.ndarray:
    """Run the past-only filter over rows in time order; each distinct key has its own state."""
    if xi == 0.0:
        return p.copy()
    out = np.empty_like(p)
    last: dict[Hashable, np.ndarray] = {}
    for i, key in enumerate(keys.tolist()):
        prev = last.get(key)
        cur = p[i] if prev is None else xi * prev + (1.0 - xi) * p[i]
        out[i] = cur
        last[key] = cur
    return out


class PosteriorFilter:
    """Streaming form of the posterior filter, one state per key."""

    def __init__(self, xi: float) -> None:
        if not 0.0 <= xi < 1.0:
            raise ValueError(f"xi must be in [0, 1), got {xi}")
        self.xi = xi
        self._state: dict[Hashable, tuple[float, float, float]] = {}

    def update(self, key: Hashable, p: tuple[float, float, float]) -> tuple[float, float, float]:
        prev = self._state.get(key)
        if prev is None:
            cur = p
        else:
            xi = self.xi
            cur = (
                xi * prev[0] + (1 - xi) * p[0],
                xi * prev[1] + (1 - xi) * p[1],
                xi * prev[2] + (1 - xi) * p[2],
            )
        self._state[key] = cur
        return cur

    def reset(self, key: Hashable | None = None) -> None:
        if key is None:
            self._state.clear()
        else:
            self._state.pop(key, None)


class ScoreSmoother:
    """Past-only EMA of (g+, g-) per claim for the live operating point; xi = 0 passes through."""

    def __init__(self, xi: float) -> None:
        if not 0.0 <= xi < 1.0:
            raise ValueError(f"xi must be in [0, 1), got {xi}")
        self.xi = xi
        self._state: dict[str, tuple[float, float]] = {}

    def update(self, claim: str, g_plus: float, g_minus: float) -> tuple[float, float]:
        if self.xi == 0.0:
            return g_plus, g_minus
        prev = self._state.get(claim)
        if prev is None:
            cur = (g_plus, g_minus)
        else:
            cur = (
                self.xi * prev[0] + (1 - self.xi) * g_plus,
                self.xi * prev[1] + (1 - self.xi) * g_minus,
            )
        self._state[claim] = cur
        return cur

    def tracks(self, claim: str) -> bool:
        """True while the claim has a running average."""
        return claim in self._state

    def reset(self, claim: str | None = None) -> None:
        if claim is None:
            self._state.clear()
        else:
            self._state.pop(claim, None)


class _RunHysteresis(Generic[_T]):
    """Per key, a shown value that moves to a new reading only after ``frames[reading]`` consecutive
    frames read it; any other reading in between restarts the count. What both hysteresis classes
    below share."""

    def __init__(self, frames: dict[_T, int], initial: _T) -> None:
        if min(frames.values()) < 1:
            raise ValueError(f"frame counts must be >= 1, got {tuple(frames.values())}")
        self.frames = frames
        self._initial = initial
        self._shown: dict[str, _T] = {}
        self._candidate: dict[str, tuple[_T, int]] = {}

    def _value(self, key: str) -> _T:
        return self._shown.get(key, self._initial)

    def _count(self, key: str, reading: _T) -> int:
        """Count one frame towards ``reading`` (restarting the run when it changes); its length."""
        cand, n = self._candidate.get(key, (reading, 0))
        n = n + 1 if cand == reading else 1
        self._candidate[key] = (reading, n)
        return n

    def _step(self, key: str, reading: _T) -> _T:
        """The shown value after one frame that read ``reading``."""
        shown = self._value(key)
        if reading == shown:
            self._candidate.pop(key, None)
            return shown
        if self._count(key, reading) >= self.frames[reading]:
            self._shown[key] = reading
            self._candidate.pop(key, None)
            return reading
        return shown

    def reset(self, key: str | None = None) -> None:
        if key is None:
            self._shown.clear()
            self._candidate.clear()
        else:
            self._shown.pop(key, None)
            self._candidate.pop(key, None)


class StateDebouncer(_RunHysteresis[ClaimState]):
    """Hysteresis on decided claim states: a new state is shown only after it held for N frames.

    Per claim, the shown state moves to a newly decided state only when that state has been decided
    on ``frames[state]`` consecutive frames; any other decision in between restarts the count. The
    first decision for a claim needs the same count from insufficient (the state before anything is
    seen). One frame counts for every state when all counts are 1 (no hysteresis).
    """

    def __init__(self, support_frames: int, contradiction_frames: int, insufficient_frames: int) -> None:
        frames = {
            ClaimState.SUPPORTED: support_frames,
            ClaimState.CONTRADICTED: contradiction_frames,
            ClaimState.INSUFFICIENT: insufficient_frames,
        }
        super().__init__(frames, ClaimState.INSUFFICIENT)

    def shown(self, claim: str) -> ClaimState:
        return self._value(claim)

    def update(self, claim: str, decided: ClaimState, visual_support: bool = False) -> ClaimState:
        """The state to show after a frame decided ``decided``. ``visual_support``: the image showed
        support that the verifier withheld for an unverified prerequisite; such a frame counts
        towards the support count (the dwell is about what the camera sees) but is never shown as
        supported, so a chain of steps seen done settles one frame after another, not one dwell
        after another."""
        shown = self.shown(claim)
        if visual_support and decided != ClaimState.SUPPORTED and shown == ClaimState.INSUFFICIENT:
            self._count(claim, ClaimState.SUPPORTED)
            return shown
        return self._step(claim, decided)


class SwitchHysteresis(_RunHysteresis[bool]):
    """Hysteresis on a per-claim yes/no reading: it turns on after ``on_frames`` consecutive frames
    read yes and off after ``off_frames`` read no; 1 and 1 follow the reading frame by frame.

    Why: the ``memory_in_view`` rule (``ReasoningEngine.shown_state``) shows verified work
    insufficient while every cue of its claim is hidden, read per frame from the role scores; a
    housing read at detector confidence near ``hidden_role_score`` switched between supported and
    insufficient several times a second (``ReasoningConfig.live``).
    """

    def __init__(self, on_frames: int, off_frames: int) -> None:
        super().__init__({True: on_frames, False: off_frames}, False)

    def value(self, key: str) -> bool:
        return self._value(key)

    def update(self, key: str, reading: bool) -> bool:
        """The switch after one frame that read ``reading``."""
        return self._step(key, reading)


class StepHysteresis:
    """Proposal hysteresis: the shown current step changes only after another step led long enough.

    A new leader is shown once it has led ``frames`` consecutive frames **and** ``dwell_s`` seconds of
    capture time; a step that stops leading before that restarts the count, so a flicker of the
    proposal, or a step the proposal only passes through while it catches up with work already done
    (step 1, step 2, step 3 within a second), never reaches the operator. With ``dwell_s`` > 0 the
    first step needs the dwell too (until then nothing is shown: :attr:`settled` is False and
    :meth:`update` returns the leader for internal use); with ``dwell_s`` = 0 the first step is shown
    at once.
    """

    def __init__(self, frames: int, dwell_s: float = 0.0) -> None:
        if frames < 1:
            raise ValueError(f"frames must be >= 1, got {frames}")
        if dwell_s < 0.0:
            raise ValueError(f"dwell_s must be >= 0, got {dwell_s}")
        self.frames = frames
        self.dwell_s = dwell_s
        self.shown: str | None = None
        self._candidate: tuple[str, int, float] | None = None  # step, frames led, leading since

    @property
    def settled(self) -> bool:
        """True once a step is shown."""
        return self.shown is not None

    def force(self, step: str) -> None:
        """Show ``step`` now (an operator label moved the procedure on: not a flicker)."""
        self.shown, self._candidate = step, None

    def update(self, leader: str, t: float = 0.0) -> str:
        """The step to show after a frame at capture time ``t`` (seconds) whose leader is ``leader``."""
        if leader == self.shown or (self.shown is None and self.dwell_s == 0.0):
            self.shown = leader
            self._candidate = None
            return leader
        if self._candidate is not None and self._candidate[0] == leader:
            _, n, since = self._candidate
            n += 1
        else:
            n, since = 1, t
        need_frames = 1 if self.shown is None else self.frames
        if n >= need_frames and t - since >= self.dwell_s:
            self.shown, self._candidate = leader, None
        else:
            self._candidate = (leader, n, since)
        return self.shown if self.shown is not None else leader
