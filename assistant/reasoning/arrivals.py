"""Which claim's part the operator has just put in place: slot arrivals from the evidence stream.

A bare "yes, it's in" or "no, that is wrong" with nothing asked and nothing just said is about
what the operator has just done. The perception layer says per frame whether a claim's slot holds
a part of its family (``ClaimEvidence.slot_occupied``: a detection, or a track hidden a moment ago,
near the target). An *arrival* is the first occupied frame after the slot was seen empty on at
least ``empty_frames`` frames in a row (one missed detection is not an empty slot). The latest
arrival within ``window_s`` before the operator began speaking names the claim.

Choices: a slot occupied from the first frame it is seen is not an arrival (the part was there
before the session looked); a slot not seen (no target: ``None``) neither empties nor fills it;
parts of two different slots arriving on the same frame are no arrival at all (``slots`` says
which claims share a slot: a part and its look-alikes in one target): an operator puts one part in
place at a time, so that is the camera coming back to slots it had lost, and a bare "no, that is
wrong" about the large gear just put in was taken for the small gear that came back into view -
unless exactly one of those slots fills for the first time in the session: the others were seen
filled before and are coming back into view (a hand carrying the large gear over the housing had
hidden the small gear seated since the start; both slots then read filled on one frame, and "no,
not too long" about the wrong large gear just put in went to the small gear: random_1109 of the
simulated cell, a false contradiction on 40 % of its claim-frames).

Each claim keeps its last ``history`` arrivals, not only the latest: the words are resolved when
their transcript is final, a second or two after the operator began, and an arrival in between
(the same gear read in and out of its slot) had hidden the one before the words, so "no, that is
wrong" about the wrong large gear just put in answered the earlier "is the small gear in?"
(random_1300 of the simulated cell).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping

from kb import TaskKB
from protocols import ClaimEvidence

__all__ = ["SlotArrivals", "claim_slots"]


class SlotArrivals:
    """Per claim: consecutive empty frames and the time of the latest arrival (session clock, s)."""

    def __init__(
        self, empty_frames: int = 3, slots: Mapping[str, str] | None = None, history: int = 16
    ) -> None:
        if empty_frames < 1:
            raise ValueError(f"empty_frames must be >= 1, got {empty_frames}")
        if history < 1:
            raise ValueError(f"history must be >= 1, got {history}")
        self.empty_frames = empty_frames
        self.history = history
        self.slots = dict(slots or {})  # claim -> its slot (claims without an entry: a slot each)
        self._empty: dict[str, int] = {}
        self._arrived: dict[str, deque[float]] = {}  # claim -> its last ``history`` arrival times
        self._seen_filled: set[str] = set()  # slots seen occupied at some frame

    def update(self, claims: Mapping[str, ClaimEvidence], t: float) -> None:
        now: list[str] = []
        for cid, ev in claims.items():
            occupied = ev.slot_occupied
            if occupied is None:
                continue
            if occupied:
                if self._empty.get(cid, 0) >= self.empty_frames:
                    now.append(cid)
                self._empty[cid] = 0
            else:
                self._empty[cid] = self._empty.get(cid, 0) + 1
        filling = {self.slots.get(cid, cid) for cid in now}
        if len(filling) > 1:  # coming back into view, unless one of them fills for the first time
            first = filling - self._seen_filled
            filling = first if len(first) == 1 else filling
        if len(filling) == 1:  # one slot filled: a part put in place
            for cid in now:
                if self.slots.get(cid, cid) in filling:
                    self._arrived.setdefault(cid, deque(maxlen=self.history)).append(t)
        self._seen_filled |= {self.slots.get(cid, cid) for cid, ev in claims.items() if ev.slot_occupied}

    def latest(self, ref: float, window_s: float, among: set[str] | None = None) -> str | None:
        """The claim whose part arrived last, at most ``window_s`` before ``ref`` (and not after it)."""
        recent = [
            (t, cid)
            for cid, times in self._arrived.items()
            if among is None or cid in among
            for t in times
            if ref - window_s <= t <= ref
        ]
        return max(recent)[1] if recent else None

    def arrived_since(self, claim: str, t: float) -> bool:
        """Whether the claim's part arrived in its slot after ``t``."""
        times = self._arrived.get(claim)
        return bool(times) and times[-1] > t

    def reset(self) -> None:
        self._empty.clear()
        self._arrived.clear()
        self._seen_filled.clear()


def claim_slots(kb: TaskKB) -> dict[str, str]:
    """Claim -> its slot: the target and the part's look-alike family (twins' claims share it)."""
    out = {}
    for c in kb.claims:
        part, target = c.entities.get("part"), c.entities.get("target")
        if part is None:
            continue
        family = sorted({part, *kb.part(part).confusable_with})
        out[c.id] = f"{target}:{','.join(family)}"
    return out
