"""Learning cost against the number of role records (``inspect-assist bench learn --records``).

Trace hours are what an operator site produces; record count is what the reduce step (the fit)
pays for. The records are a real extraction's role records (a corpus's traces through the map step,
kept and rejected alike), replicated into new sessions and episodes (``<session>#<k>``) until each
size is reached, so claims, roles, gate reasons, weights and displacements keep the corpus's mix and
the leave-one-session-out calibration sees as many sessions as a real corpus of that size would
(why replicate: 10^5 records would take about 250 hours of rendered sessions).

Each size times the three parts of ``inspection.learn.fit_policy``: the requirement calibration
(``choose_beta``: LOSO role NLL), the geometric calibration (``choose_kernel``: LOSO Brier loss) and
the fit itself (R, P(a|c,q), the artifact) with both settings fixed. The map step (reading traces,
keypoint flow) grows with trace hours and is measured by the trace-hours table, not here.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from inspection.learn import KBSource, LearningSettings, TraceOutcome, fit_policy
from inspection.policy.tuning import choose_beta, choose_kernel
from protocols import PolicyRecord, TraceProvenance

__all__ = ["FitTiming", "replicate_records", "time_fit"]


@dataclass(frozen=True)
class FitTiming:
    records: int
    sessions: int
    calibrate_requirements_s: float
    calibrate_kernel_s: float
    fit_s: float

    @property
    def total_s(self) -> float:
        return self.calibrate_requirements_s + self.calibrate_kernel_s + self.fit_s

    def as_dict(self) -> dict[str, float | int]:
        return {"records": self.records, "sessions": self.sessions,
                "calibrate_requirements_s": round(self.calibrate_requirements_s, 4),
                "calibrate_kernel_s": round(self.calibrate_kernel_s, 4), "fit_s": round(self.fit_s, 4),
                "total_s": round(self.total_s, 4)}  # fmt: skip


def replicate_records(records: Sequence[PolicyRecord], n: int) -> list[PolicyRecord]:
    """``n`` records: the originals, then copies in new sessions/episodes (``#1``, ``#2``, ...)."""
    if not records:
        raise ValueError("no records to replicate (the corpus yielded no role records)")
    if n < 1:
        raise ValueError(f"record count must be >= 1, got {n}")
    out: list[PolicyRecord] = []
    k = 0
    while len(out) < n:
        for r in records[: n - len(out)]:
            out.append(r if k == 0 else r.model_copy(update={"session": f"{r.session}#{k}",
                                                             "episode": f"{r.episode}#{k}"}))  # fmt: skip
        k += 1
    return out


def time_fit(
    kb: KBSource, records: Sequence[PolicyRecord], settings: LearningSettings = LearningSettings()
) -> FitTiming:
    """Seconds of each part of the reduce step on ``records`` (module docstring)."""
    t0 = time.perf_counter()
    beta, _ = choose_beta(kb.kb, records)
    t1 = time.perf_counter()
    kernel, _ = choose_kernel(records)
    t2 = time.perf_counter()
    provenance = TraceProvenance(file="replicated", sha256="", session="replicated", kb_digest=kb.digest)
    outcome = TraceOutcome(file="replicated", provenance=provenance, records=list(records))
    fit_policy(kb, [outcome], settings.model_copy(update={"beta": beta, "kernel": kernel}))
    t3 = time.perf_counter()
    return FitTiming(len(records), len({r.session for r in records}), t1 - t0, t2 - t1, t3 - t2)
