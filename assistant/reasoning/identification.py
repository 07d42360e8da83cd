"""Which part the operator holds, as the part query ("which part am I holding?") reads it.

Why its own module: the answer is a guess from three sources of different strength, and the
responder only words it. In order:

1. **lifted** - the latest part seen lifted out of view a moment ago whose step is not complete
   (``SessionView.held``, ``handling.py``: a hand hides most of what it grips);
2. **inferred** - a part of the step at hand seen a moment ago and not since
   (``SessionView.out_of_sight``: the lift went unseen, and the part the step needs is the one the
   operator picks up); the answer says it is an inference;
3. **taken instead** - with the step's part still in view, a look-alike of it seen a moment ago and
   not since: the one that left is the one picked up (the wrong part, and the answer says it is
   not used in this build); also said as an inference;
4. **in view** - the most confident part in view, parts of steps not complete first.

A look-alike in view (``HeldGuess.lookalike_in_view``): when the part in view (4) is a look-alike
of a part the step at hand needs and no detection of that part is in view, the glasses see the
twin but not the hand's part - an operator at that step has picked up one of the two, and the one in
view most likely lies where it was. The answer then names both and asks to be shown, never the
twin alone.

Measured with the identity probe (``clients.evaluation.identity_probe``: the part query asked after
every frame) on replays of the simulated cell's streams; named answers right while a part is
carried, before -> look-alike in view -> also taken instead (named answers of 520 / 1040 frames):

* seeds 1000-1009: 0.880 (459) -> 0.880 (459) -> 0.924 (463);
* seeds 2000-2009: 0.696 (273) -> 0.734 (259) -> 0.814 (263);
* seeds 2100-2109 (where the taken-instead case was found): 0.537 (445) -> 0.557 (429) -> 0.690 (374);
* seeds 2200-2209 and 1800-1909 (not looked at for either rule): 0.805 (339) -> 0.808 (338) ->
  0.840 (325); 0.686 (745) -> 0.703 (727) -> 0.866 (604) (the look-alike rule gave 0.710 (724)
  at the live tau+ 0.30, the base of the last step; the other sets are alike at 0.35 and 0.30).

The cost is with nothing in hand: a look-alike that leaves the view because the camera turned is
taken for picked up, and the table's part is no longer named. Named answers right with nothing
carried after both rules, and how many: 0.851 (2603) -> 0.853 (2400), 0.819 (2630) -> 0.823 (2566),
0.812 (3227) -> 0.819 (3000), 0.877 (2788) -> 0.864 (2673), 0.862 (5187) -> 0.857 (4762).
"""

from __future__ import annotations

from dataclasses import dataclass

from assistant.reasoning.handling import HeldPart
from assistant.reasoning.responses import SessionView
from kb import TaskKB
from protocols import Detection

__all__ = ["HeldGuess", "guess_held_part"]


@dataclass(frozen=True, slots=True)
class HeldGuess:
    """The part the operator most likely holds, as its best reading."""

    part: Detection | HeldPart
    inferred: bool = False  # only the step at hand says so (out of sight, no lift seen)
    lookalike_in_view: bool = False  # a look-alike of the step's part in view, the step's part not

    @property
    def label(self) -> str:
        return self.part.label


def guess_held_part(kb: TaskKB, view: SessionView) -> HeldGuess | None:
    """The held part by the order of the module docstring; None when nothing is seen or remembered."""

    def open_part(label: str) -> int:
        steps = [s.id for s in kb.steps if label in s.parts]
        return 0 if steps and all(view.memory.step_complete(s) for s in steps) else 1

    lifted = next((h for h in view.held if open_part(h.label)), None)
    if lifted is not None:
        return HeldGuess(lifted)
    current = view.current_step()
    needed = set(kb.step(current).parts) if current is not None else set()
    gone = next((h for h in view.out_of_sight if h.label in needed), None)
    if gone is not None:
        return HeldGuess(gone, inferred=True)
    if view.evidence is None:
        return None
    known = {p.id for p in kb.parts}
    dets = [d for d in view.evidence.detections if d.label in known]
    twins = {t for p in needed for t in kb.part(p).confusable_with} - needed
    in_view = {d.label for d in dets}
    if needed and needed <= in_view:
        taken = next((h for h in view.out_of_sight if h.label in twins), None)
        if taken is not None:
            return HeldGuess(taken, inferred=True)
    if not dets:
        return None
    best = max(dets, key=lambda d: (open_part(d.label), d.confidence))
    unseen_needed = not needed & {d.label for d in dets}
    return HeldGuess(best, lookalike_in_view=best.label in twins and unseen_needed)
