"""The detector comparison repeated over seeds and scored on several test domains (issue: identity).

One run of :func:`~assistant.twinswap.experiment.train_comparison` per seed trains the three
students (and the teacher, unless one is given) with that seed: composition of the cut-and-paste
pairs, initialisation and batch order all follow it, in a folder of its own (``work/seed<s>``).
Every student of every seed is then scored with the Detector Protocol on the test split of every
test domain (``same``: the training export; ``shifted``: the held-out nuisances of the simulated
cell's shifted export), and each metric is summarised as ``{mean, sd}`` over seeds.

Choices: the exports are fixed across seeds, so the sd measures run-to-run training noise (what a
claimed gain must beat), not test-set sampling; the sd is the sample standard deviation (ddof 1)
and 0 with one seed; given weights are the same for every seed, so they are accepted only for a
single seed (a given teacher is shared by all seeds).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from assistant.perception.metrics import DetectorMetrics
from assistant.twinswap.experiment import TRAININGS, ComparisonConfig, evaluate_weights, train_comparison

__all__ = [
    "METRICS",
    "DomainInfo",
    "MetricSummary",
    "SeedRun",
    "SweepConfig",
    "SweepResult",
    "run_sweep",
    "summarise",
    "sweep_markdown",
]

METRICS = ("box_recall", "correct_recall", "matched_acc", "hp_err", "correct_f1")
_ROW_NAMES = {"real": "Plain renders", "unpaired": "Unpaired synthetic", "pi_twinswap": "PI-TwinSwap"}


class SweepConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    comparison: ComparisonConfig  # seed and work are replaced per seed
    seeds: tuple[int, ...] = Field(min_length=1)
    domains: dict[str, Path] = Field(min_length=1)  # test domain -> export whose test split is scored
    split: str = "test"

    @field_validator("seeds")
    @classmethod
    def _unique(cls, v: tuple[int, ...]) -> tuple[int, ...]:
        if len(set(v)) != len(v):
            raise ValueError(f"seeds must be distinct, got {list(v)}")
        return v

    @model_validator(mode="after")
    def _weights_for_one_seed(self) -> SweepConfig:
        if self.comparison.weights and len(self.seeds) > 1:
            raise ValueError("given weights are the same for every seed: use them with one seed only")
        return self


class MetricSummary(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    mean: float
    sd: float  # sample standard deviation over seeds; 0 with one seed


class DomainInfo(BaseModel):
    """Which data a test domain's figures come from (read from the export's ``config.json``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    export: Path
    world: str | None
    data_seed: int | None
    domain: str | None
    images: int
    boxes: int


class SeedRun(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)

    seed: int
    weights: dict[str, Path]
    results: dict[str, dict[str, DetectorMetrics]]  # domain -> training -> metrics


class SweepResult(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)

    runs: tuple[SeedRun, ...]
    domains: dict[str, DomainInfo]
    summary: dict[str, dict[str, dict[str, MetricSummary]]]  # domain -> training -> metric -> {mean, sd}

    def summary_json(self) -> dict[str, dict[str, dict[str, dict[str, float]]]]:
        """``detector.json``: domain -> training -> metric -> ``{mean, sd}`` (4 decimals)."""
        return {
            d: {
                t: {m: {"mean": round(s.mean, 4), "sd": round(s.sd, 4)} for m, s in ms.items()}
                for t, ms in ts.items()
            }
            for d, ts in self.summary.items()
        }

    def runs_json(self) -> dict[str, object]:
        """Every seed's raw rows and counts, from which the summary can be recomputed."""
        return {
            "domains": {d: info.model_dump(mode="json") for d, info in self.domains.items()},
            "runs": [
                {
                    "seed": r.seed,
                    "weights": {k: str(v) for k, v in r.weights.items()},
                    "results": {
                        d: {t: {**m.row(), "counts": m.counts} for t, m in ts.items()}
                        for d, ts in r.results.items()
                    },
                }
                for r in self.runs
            ],
        }


def _mean_sd(values: list[float]) -> MetricSummary:
    mean = sum(values) / len(values)
    if len(values) < 2:
        return MetricSummary(mean=mean, sd=0.0)
    var = sum((v - mean) ** 2 for v in values) / (len(values) - 1)
    return MetricSummary(mean=mean, sd=math.sqrt(var))


def summarise(runs: list[SeedRun]) -> dict[str, dict[str, dict[str, MetricSummary]]]:
    """Mean and sample sd over seeds of every metric, per domain and training."""
    if not runs:
        raise ValueError("no runs to summarise")
    out: dict[str, dict[str, dict[str, MetricSummary]]] = {}
    for domain, trainings in runs[0].results.items():
        out[domain] = {}
        for training in trainings:
            rows = [r.results[domain][training].row() for r in runs]
            out[domain][training] = {m: _mean_sd([row[m] for row in rows]) for m in METRICS}
    return out


def _domain_info(export: Path, split: str, metrics: DetectorMetrics) -> DomainInfo:
    config: dict = {}
    path = Path(export) / "config.json"
    if path.is_file():
        config = json.loads(path.read_text())
    images = len(list((Path(export) / "images" / split).glob("*.jpg")))
    return DomainInfo(
        export=Path(export),
        world=config.get("world"),
        data_seed=config.get("seed"),
        domain=config.get("domain", "same" if config else None),
        images=images,
        boxes=int(metrics.counts.get("gt", 0)),
    )


def run_sweep(
    cfg: SweepConfig, confusable: Mapping[str, list[str]], log: Callable[[str], object] = print
) -> SweepResult:
    """Train the comparison once per seed and score every training on every domain."""
    base = cfg.comparison
    work = Path(base.work)
    runs: list[SeedRun] = []
    for seed in cfg.seeds:
        log(f"seed {seed}: training the comparison in {work / f'seed{seed}'}")
        run_cfg = base.model_copy(update={"seed": seed, "work": work / f"seed{seed}"})
        weights = train_comparison(run_cfg, log)
        results: dict[str, dict[str, DetectorMetrics]] = {}
        for domain, export in cfg.domains.items():
            results[domain] = {}
            for training in TRAININGS:
                m = evaluate_weights(
                    weights[training],
                    export,
                    confusable,
                    cfg.split,
                    conf=base.conf,
                    iou=base.iou,
                    imgsz=base.imgsz,
                )
                results[domain][training] = m
                log(
                    f"seed {seed} {domain} {training}: {json.dumps({k: round(v, 3) for k, v in m.row().items()})}"
                )
        runs.append(SeedRun(seed=seed, weights=weights, results=results))
    first = runs[0].results
    domains = {d: _domain_info(e, cfg.split, first[d][TRAININGS[0]]) for d, e in cfg.domains.items()}
    return SweepResult(runs=tuple(runs), domains=domains, summary=summarise(runs))


def sweep_markdown(result: SweepResult, conf: float, iou: float) -> str:
    """The table of ``detector.md``: one block per domain, ``mean ± sd`` cells, and where the data is from."""
    seeds = [r.seed for r in result.runs]
    lines = [
        f"Detector Protocol at confidence {conf:.2f}, IoU {iou:.2f}; mean ± sd over {len(seeds)} training "
        f"seed(s) {', '.join(map(str, seeds))} (sample sd; 0 with one seed).",
        "",
    ]
    for domain, trainings in result.summary.items():
        info = result.domains[domain]
        world = f"simulated {info.world} cell" if info.world else "export"
        lines += [
            f"**Test domain `{domain}`**: {world}, test split of {info.export} "
            f"(data seed {info.data_seed}, domain {info.domain}): {info.images} images, {info.boxes} boxes.",
            "",
            "| Training | Box R | Correct R | Matched Acc | HP Err | Correct F1 |",
            "|---|---|---|---|---|---|",
        ]
        for training, ms in trainings.items():
            cells = " | ".join(f"{ms[m].mean:.3f} ± {ms[m].sd:.3f}" for m in METRICS)
            lines.append(f"| {_ROW_NAMES.get(training, training)} | {cells} |")
        lines.append("")
    return "\n".join(lines)
