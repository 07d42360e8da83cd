"""The detector comparison of the paper's Detector Protocol (Table tab:detector) on an export.

Three trainings of the same student with identical hyper-parameters (augmentation off for all, so
the only differences are data and loss):

* ``real``        - plain renders only (``s*`` images: no identity-swap pairs), the stand-in for the
                    paper's "real images" row, trained from the yaml for ``epochs``;
* ``unpaired``    - ``real`` fine-tuned for ``finetune_epochs`` on the composed set (plain renders,
                    simulator re-rendered swap pairs and cut-and-paste pairs) with the detection
                    objective and no pair metadata;
* ``pi_twinswap`` - ``real`` fine-tuned for the same epochs on the same images with pair-aware
                    sampling and Eq. pi_twinswap_loss against the teacher.

Like the paper's student ("initialized from Gear8 training"), both calibrations start from an
earlier training; starting both from the same checkpoint keeps their comparison exact and halves
the CPU cost. The teacher is a larger model trained longer (``teacher_epochs``) on the composed set
with the plain objective. All three students are evaluated on the export's held-out ``test`` split
at confidence 0.10 and IoU 0.50.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Literal

import cv2
import yaml
from pydantic import BaseModel, ConfigDict, Field

from assistant.perception.detector import Detector, DetectorConfig
from assistant.perception.metrics import DetectorMetrics, FrameResult, GroundTruth, evaluate_frames
from assistant.twinswap._dataset import DatasetError, PairRecord, dataset_names, load_pairs, twin_classes
from assistant.twinswap.compositor import CompositorConfig, CutPasteCompositor
from assistant.twinswap.losses import TwinSwapLossConfig

__all__ = [
    "TRAININGS",
    "ComparisonConfig",
    "TrainingData",
    "evaluate_weights",
    "markdown_table",
    "prepare_training_data",
    "run_comparison",
    "train_comparison",
]

TRAININGS = ("real", "unpaired", "pi_twinswap")


class ComparisonConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    export: Path  # the simulated cell's dataset export
    work: Path  # runs, composed pairs and data yamls go here
    student: str = "yolo26n.yaml"
    teacher_model: str = "yolo26s.yaml"
    epochs: int = Field(default=30, ge=1)  # the plain-render student (the starting point)
    finetune_epochs: int = Field(default=8, ge=1)  # unpaired and PI-TwinSwap calibrations
    # Calibrations continue a trained model: a lower learning rate and no warm-up (ultralytics'
    # warm-up starts biases at lr 0.1, which undoes much of the starting point).
    finetune_lr0: float = Field(default=0.0005, gt=0.0)
    finetune_warmup_epochs: float = Field(default=0.0, ge=0.0)
    teacher_epochs: int = Field(default=12, ge=1)
    imgsz: int = Field(default=320, ge=32)
    batch: int = Field(default=8, ge=2)
    workers: int = Field(default=1, ge=0)
    seed: int = 0
    n_composed: int = Field(default=100, ge=0)
    loss: TwinSwapLossConfig = Field(default_factory=TwinSwapLossConfig)
    conf: float = Field(default=0.10, ge=0.0, le=1.0)
    iou: float = Field(default=0.50, gt=0.0, le=1.0)
    # Already-trained weights: a training given here is evaluated, not re-run.
    weights: dict[str, Path] = Field(default_factory=dict)
    teacher: Path | None = None


class TrainingData(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    real_yaml: Path
    mixed_yaml: Path
    names: dict[int, str]
    pairs: tuple[PairRecord, ...]
    twins: dict[int, int]
    n_real: int
    n_mixed: int


def _images(folder: Path) -> list[Path]:
    return sorted(folder.glob("*.jpg"))


def prepare_training_data(cfg: ComparisonConfig) -> TrainingData:
    """Compose cut-and-paste pairs and write the two training yamls (plain-only and composed)."""
    export = Path(cfg.export).resolve()
    work = Path(cfg.work).resolve()
    names = dataset_names(export)
    for split in ("train", "val", "test"):
        if not (export / "images" / split).is_dir():
            raise DatasetError("no_split", f"{export}/images/{split} not found")
    composed = work / "composed"
    n_comp = 0
    if cfg.n_composed > 0:
        if (composed / "pairs.jsonl").is_file() and len(load_pairs(composed)) >= cfg.n_composed:
            n_comp = len(load_pairs(composed))
        else:
            n_comp = CutPasteCompositor(
                export, CompositorConfig(n_pairs=cfg.n_composed, seed=cfg.seed)
            ).compose(composed)
    work.mkdir(parents=True, exist_ok=True)
    plain = [p for p in _images(export / "images" / "train") if not p.stem.startswith("p")]
    mixed = _images(export / "images" / "train") + (_images(composed / "images" / "train") if n_comp else [])
    (work / "real_train.txt").write_text("".join(f"{p}\n" for p in plain))
    (work / "mixed_train.txt").write_text("".join(f"{p}\n" for p in mixed))
    common = {"val": str(export / "images" / "val"), "test": str(export / "images" / "test"), "names": names}
    real_yaml, mixed_yaml = work / "real.yaml", work / "mixed.yaml"
    real_yaml.write_text(yaml.safe_dump({"train": str(work / "real_train.txt"), **common}, sort_keys=False))
    mixed_yaml.write_text(yaml.safe_dump({"train": str(work / "mixed_train.txt"), **common}, sort_keys=False))
    pairs = tuple(p for p in load_pairs(export, "train") + (load_pairs(composed) if n_comp else []))
    return TrainingData(
        real_yaml=real_yaml,
        mixed_yaml=mixed_yaml,
        names=names,
        pairs=pairs,
        twins=twin_classes(list(pairs), names),
        n_real=len(plain),
        n_mixed=len(mixed),
    )


def _truths(label_file: Path, names: Mapping[int, str], w: int, h: int) -> list[GroundTruth]:
    out = []
    if not label_file.is_file():
        return out
    for line in label_file.read_text().splitlines():
        parts = line.split()
        if len(parts) != 5:
            continue
        c, cx, cy, bw, bh = int(parts[0]), *(float(v) for v in parts[1:])
        out.append(
            GroundTruth(
                label=names.get(c, str(c)),
                box=((cx - bw / 2) * w, (cy - bh / 2) * h, (cx + bw / 2) * w, (cy + bh / 2) * h),
            )
        )
    return out


def evaluate_weights(
    weights: Path,
    export: Path,
    confusable: Mapping[str, list[str]],
    split: str = "test",
    conf: float = 0.10,
    iou: float = 0.50,
    imgsz: int = 320,
    batch: int = 8,
    precision: Literal["float32", "int8"] = "float32",
) -> DetectorMetrics:
    """Detector Protocol metrics of one checkpoint on one split of an export."""
    export = Path(export)
    names = dataset_names(export)
    det = Detector(weights, DetectorConfig(imgsz=imgsz, conf=conf, precision=precision))
    files = _images(export / "images" / split)
    if not files:
        raise DatasetError("empty_split", f"no images in {export}/images/{split}")
    frames: list[FrameResult] = []
    for k in range(0, len(files), batch):
        chunk = files[k : k + batch]
        imgs = [cv2.cvtColor(cv2.imread(str(f)), cv2.COLOR_BGR2RGB) for f in chunk]
        for f, img, raw in zip(chunk, imgs, det.detect_raw(imgs), strict=True):
            h, w = img.shape[:2]
            preds = [
                (det.names.get(int(c), str(c)), tuple(float(v) for v in b), float(s))
                for b, s, c in zip(raw.boxes, raw.conf, raw.cls, strict=True)
            ]
            frames.append(
                FrameResult(
                    predictions=preds,
                    truths=_truths(export / "labels" / split / f"{f.stem}.txt", names, w, h),
                )
            )  # type: ignore[arg-type]
    return evaluate_frames(frames, confusable, conf=conf, iou=iou)


def markdown_table(results: Mapping[str, DetectorMetrics]) -> str:
    rows = {"real": "Plain renders", "unpaired": "Unpaired synthetic", "pi_twinswap": "PI-TwinSwap"}
    lines = [
        "| Training | Box R | Correct R | Matched Acc | HP Err | Correct F1 |",
        "|---|---|---|---|---|---|",
    ]
    for key, m in results.items():
        lines.append(
            f"| {rows.get(key, key)} | {m.box_recall:.3f} | {m.correct_recall:.3f} | {m.matched_acc:.3f} | "
            f"{m.hp_err:.3f} | {m.correct_f1:.3f} |"
        )
    return "\n".join(lines) + "\n"


def train_comparison(cfg: ComparisonConfig, log: Callable[[str], object] = print) -> dict[str, Path]:
    """Train what is missing (teacher, three students); the weights of every training by name."""
    from assistant.twinswap.trainer import TrainConfig, train_detector

    work = Path(cfg.work).resolve()
    data = prepare_training_data(cfg)
    log(
        f"training data: {data.n_real} plain images, {data.n_mixed} composed-set images, {len(data.pairs)} pairs"
    )
    common = {
        "imgsz": cfg.imgsz,
        "batch": cfg.batch,
        "workers": cfg.workers,
        "seed": cfg.seed,
        "project": work / "runs",
    }
    weights: dict[str, Path] = {k: Path(v) for k, v in cfg.weights.items()}
    teacher = cfg.teacher
    if "pi_twinswap" not in weights and teacher is None:
        log(f"training teacher {cfg.teacher_model} for {cfg.teacher_epochs} epochs")
        teacher = train_detector(
            TrainConfig(
                data=data.mixed_yaml,
                model=cfg.teacher_model,
                epochs=cfg.teacher_epochs,
                name="teacher",
                **common,
            )
        )
    if "real" not in weights:
        log(f"training the plain-render student {cfg.student} for {cfg.epochs} epochs")
        weights["real"] = train_detector(
            TrainConfig(data=data.real_yaml, model=cfg.student, epochs=cfg.epochs, name="real", **common)
        )
    start = str(weights["real"])
    tune = {**common, "lr0": cfg.finetune_lr0, "warmup_epochs": cfg.finetune_warmup_epochs}
    if "unpaired" not in weights:
        log(f"fine-tuning unpaired synthetic for {cfg.finetune_epochs} epochs")
        weights["unpaired"] = train_detector(
            TrainConfig(
                data=data.mixed_yaml, model=start, epochs=cfg.finetune_epochs, name="unpaired", **tune
            )
        )
    if "pi_twinswap" not in weights:
        assert teacher is not None
        log(f"fine-tuning PI-TwinSwap for {cfg.finetune_epochs} epochs with teacher {teacher}")
        weights["pi_twinswap"] = train_detector(
            TrainConfig(
                data=data.mixed_yaml,
                model=start,
                epochs=cfg.finetune_epochs,
                name="pi_twinswap",
                mode="pi_twinswap",
                teacher=teacher,
                pairs=data.pairs,
                twins=data.twins,
                loss=cfg.loss,
                **tune,
            )
        )
    return weights


def run_comparison(
    cfg: ComparisonConfig, confusable: Mapping[str, list[str]], log: Callable[[str], object] = print
) -> dict[str, DetectorMetrics]:
    """Train what is missing and evaluate all three trainings on the export's test split."""
    weights = train_comparison(cfg, log)
    results: dict[str, DetectorMetrics] = {}
    for key in TRAININGS:
        results[key] = evaluate_weights(
            weights[key], cfg.export, confusable, conf=cfg.conf, iou=cfg.iou, imgsz=cfg.imgsz
        )
        log(f"{key}: {json.dumps({k: round(v, 3) for k, v in results[key].row().items()})}")
    return results
