"""``inspect-assist detector ...``: train, evaluate and run the part detector (paper: Detector Protocol).

``detector eval --out DIR`` runs the whole comparison of Table tab:detector from scratch (export the
simulated cell's dataset and its shifted-domain twin, compose cut-and-paste pairs, train a teacher
and three students per seed, evaluate on each test domain) or evaluates already-trained weights, and
writes ``DIR/detector.json`` (domain -> training -> metric -> ``{mean, sd}`` over seeds),
``DIR/detector_runs.json`` (every seed's rows and counts) and ``DIR/detector.md``.
``detector export`` renders one export; ``detector score`` scores one checkpoint on each test domain.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from clients.commands._output import EXIT_USAGE, command_group, fail
from clients.commands._task import task_file

if TYPE_CHECKING:
    from clients.sim.dataset import DatasetConfig

app = command_group("Part detector: training, evaluation, inference.")


def _confusable(task: str) -> dict[str, list[str]]:
    from kb import load_kb, shipped_task

    kb = load_kb(shipped_task(task))
    return {p.id: list(p.confusable_with) for p in kb.parts}


def _dataset_config(
    n: int, seed: int, split: str, domain: str = "same", width: int = 320, height: int = 240
) -> DatasetConfig:
    """The export settings of the command line (a usage error when they do not validate)."""
    from clients.sim.dataset import DatasetConfig

    try:
        fracs = tuple(float(v) for v in split.split(","))
        if len(fracs) != 3:
            raise ValueError("three fractions expected")
    except ValueError as exc:
        fail(f"bad --split {split!r}: {exc}", EXIT_USAGE)
    try:
        return DatasetConfig(
            n_images=n, seed=seed, split_fracs=fracs, domain=domain, width=width, height=height
        )  # type: ignore[arg-type]
    except ValueError as exc:
        fail(str(exc), EXIT_USAGE)


def _shifted_twin(data: Path) -> DatasetConfig:
    """The shifted-domain settings that render the same scenes as the export in ``data``."""
    from dataclasses import fields

    from clients.sim import default_world_path, load_world
    from clients.sim.dataset import DatasetConfig

    path = data / "config.json"
    if not path.is_file():
        fail(f"{data} has no config.json to render its shifted twin from: pass --data-shifted")
    try:
        saved = json.loads(path.read_text())
        world = load_world(default_world_path()).name
        if saved.get("world", world) != world:
            fail(f"{data} shows world {saved['world']!r}, not {world!r}: pass --data-shifted")
        keep = {f.name for f in fields(DatasetConfig)} - {"domain", "shift"}
        values = {k: (tuple(v) if isinstance(v, list) else v) for k, v in saved.items() if k in keep}
        return DatasetConfig(**values, domain="shifted")
    except (ValueError, TypeError) as exc:
        fail(f"cannot read the export settings in {path}: {exc}")


def _export(out: Path, cfg: DatasetConfig) -> None:
    """Render the simulated cell's detector dataset (the ``sim dataset`` export) into ``out``."""
    from clients.sim import WorldValidationError, default_world_path, load_world
    from clients.sim.dataset import export_dataset

    splits = ",".join(f"{f:g}" for f in cfg.split_fracs)
    typer.echo(
        f"exporting {cfg.n_images} rendered images (seed {cfg.seed}, splits {splits}, domain {cfg.domain}) to {out}"
    )
    try:
        summary = export_dataset(load_world(default_world_path()), out, cfg)
    except (WorldValidationError, OSError) as exc:
        fail(str(exc))
    typer.echo(f"exported {summary.images} images, {summary.pairs} swap pairs")


def _domains(text: str) -> list[str]:
    from clients.sim.dataset import DOMAINS

    names = [d.strip() for d in text.split(",") if d.strip()]
    bad = [d for d in names if d not in DOMAINS]
    if not names or bad or len(set(names)) != len(names):
        fail(
            f"bad --domains {text!r}: a comma-separated list of distinct names from {', '.join(DOMAINS)}",
            EXIT_USAGE,
        )
    return names


def _domain_exports(
    out: Path, data: Path | None, data_shifted: Path | None, domains: list[str], cfg: DatasetConfig
) -> dict[str, Path]:
    """Each test domain's export, rendered into OUT when not given (the shifted one as ``data``'s twin)."""
    if data is None:
        data = out / "data"
        if not (data / "data.yaml").is_file():
            _export(data, cfg)
    exports = {"same": data}
    if "shifted" in domains:
        if data_shifted is None:
            data_shifted = out / "data_shifted"
            if not (data_shifted / "data.yaml").is_file():
                _export(data_shifted, _shifted_twin(data))
        exports["shifted"] = data_shifted
    return {d: exports[d] for d in domains}


@app.command("export")
def export_cmd(
    out: Path = typer.Option(..., "--out", help="Dataset folder (data.yaml, images, labels, masks, meta)."),
    n: int = typer.Option(640, "--n", min=1, help="Images to render."),
    split: str = typer.Option("0.66,0.12,0.22", "--split", help="train,val,test fractions."),
    seed: int = typer.Option(0, "--seed"),
    domain: str = typer.Option(
        "same", "--domain", help="same (training renderer settings) or shifted (held-out nuisances)."
    ),
    width: int = typer.Option(320, "--width", min=16, max=4096),
    height: int = typer.Option(240, "--height", min=16, max=4096),
) -> None:
    """Render the simulated cell's detector dataset; one seed gives the same scenes in both domains."""
    _export(out, _dataset_config(n, seed, split, domain, width, height))


# Options that eval and score share (one definition, the same help in both).
_DATA = typer.Option(None, "--data", help="An existing export; default: export one into OUT/data.")
_DATA_SHIFTED = typer.Option(
    None, "--data-shifted", help="An existing shifted export; default: render DATA's shifted twin into OUT."
)
_DOMAINS = typer.Option("same,shifted", "--domains", help="Test domains to score: same, shifted.")
_TASK = typer.Option("gearbox", "--task", help="Shipped KB whose confusable pairs define HP Err.")


@app.command("eval")
def eval_cmd(
    out: Path = typer.Option(..., "--out", help="Folder for detector.json and detector.md."),
    data: Path | None = _DATA,
    data_shifted: Path | None = _DATA_SHIFTED,
    domains: str = _DOMAINS,
    n: int = typer.Option(640, "--n", min=10, help="Images to export when --data is not given."),
    split: str = typer.Option("0.66,0.12,0.22", "--split", help="train,val,test fractions of the export."),
    seed: int = typer.Option(0, "--seed", help="Seed of the export and of the first training run."),
    seeds: int = typer.Option(1, "--seeds", min=1, help="Training runs: seeds SEED, SEED+1, ..."),
    task: str = _TASK,
    student: str = typer.Option("yolo26n.yaml", "--student"),
    teacher_model: str = typer.Option("yolo26s.yaml", "--teacher-model"),
    epochs: int = typer.Option(30, "--epochs", min=1, help="Plain-render student epochs."),
    finetune_epochs: int = typer.Option(
        10, "--finetune-epochs", min=1, help="Unpaired / PI-TwinSwap epochs."
    ),
    teacher_epochs: int = typer.Option(12, "--teacher-epochs", min=1),
    imgsz: int = typer.Option(320, "--imgsz", min=32),
    batch: int = typer.Option(8, "--batch", min=2),
    workers: int = typer.Option(1, "--workers", min=0),
    composed: int = typer.Option(100, "--composed", min=0, help="Cut-and-paste pairs to compose."),
    work: Path | None = typer.Option(
        None, "--work", help="Runs folder (default OUT/work; one seed<S> per run)."
    ),
    weights_real: Path | None = typer.Option(None, "--weights-real"),
    weights_unpaired: Path | None = typer.Option(None, "--weights-unpaired"),
    weights_pi: Path | None = typer.Option(None, "--weights-pi"),
    teacher: Path | None = typer.Option(
        None, "--teacher", help="Trained teacher weights (skip its training; shared by every seed)."
    ),
) -> None:
    """Compare plain-render, unpaired-synthetic and PI-TwinSwap students over seeds and test domains."""
    from assistant.perception import PerceptionError
    from assistant.twinswap import DatasetError
    from assistant.twinswap.experiment import ComparisonConfig
    from assistant.twinswap.seed_sweep import SweepConfig, run_sweep, sweep_markdown

    names = _domains(domains)
    weights = {
        k: v
        for k, v in (("real", weights_real), ("unpaired", weights_unpaired), ("pi_twinswap", weights_pi))
        if v
    }
    if weights and seeds > 1:
        fail("--weights-* give one run's students: use them with --seeds 1", EXIT_USAGE)
    for p in (*weights.values(), teacher):
        if p is not None and not p.is_file():
            fail(f"weights not found: {p}")
    out.mkdir(parents=True, exist_ok=True)
    exports = _domain_exports(out, data, data_shifted, names, _dataset_config(n, seed, split))
    try:
        comparison = ComparisonConfig(
            export=exports.get("same", data or out / "data"),
            work=work or out / "work",
            student=student,
            teacher_model=teacher_model,
            epochs=epochs,
            finetune_epochs=finetune_epochs,
            teacher_epochs=teacher_epochs,
            imgsz=imgsz,
            batch=batch,
            workers=workers,
            seed=seed,
            n_composed=composed,
            weights=weights,
            teacher=teacher,
        )
        cfg = SweepConfig(comparison=comparison, seeds=tuple(range(seed, seed + seeds)), domains=exports)
        result = run_sweep(cfg, _confusable(task), log=typer.echo)
    except (PerceptionError, DatasetError, ValueError, KeyError) as exc:
        fail(str(exc))
    (out / "detector.json").write_text(json.dumps(result.summary_json(), indent=2) + "\n")
    (out / "detector_runs.json").write_text(json.dumps(result.runs_json(), indent=2) + "\n")
    table = sweep_markdown(result, comparison.conf, comparison.iou)
    (out / "detector.md").write_text(table)
    typer.echo(table)


@app.command("score")
def score_cmd(
    out: Path = typer.Option(..., "--out", help="Folder for score.json and score.md."),
    weights: Path | None = typer.Option(None, "--weights", help="Default: the shipped student."),
    data: Path | None = _DATA,
    data_shifted: Path | None = _DATA_SHIFTED,
    domains: str = _DOMAINS,
    n: int = typer.Option(640, "--n", min=10, help="Images to export when --data is not given."),
    split: str = typer.Option("0,0,1", "--split", help="train,val,test fractions of the export."),
    seed: int = typer.Option(101, "--seed", help="Export seed (the shipped student was trained on seed 0)."),
    task: str = _TASK,
    imgsz: int = typer.Option(320, "--imgsz", min=32),
    precision: str = typer.Option(
        "float32", "--precision", help="float32, or int8 (the weights' sidecar graph)."
    ),
) -> None:
    """Score one trained detector on the test split of each test domain (the domain gap, no training)."""
    from assistant.perception import DEFAULT_WEIGHTS, PerceptionError
    from assistant.twinswap import DatasetError
    from assistant.twinswap.experiment import evaluate_weights

    names = _domains(domains)
    if precision not in ("float32", "int8"):
        fail(f"bad --precision {precision!r}: float32 or int8", EXIT_USAGE)
    weights = weights or DEFAULT_WEIGHTS
    if not weights.is_file():
        fail(f"weights not found: {weights}")
    out.mkdir(parents=True, exist_ok=True)
    exports = _domain_exports(out, data, data_shifted, names, _dataset_config(n, seed, split))
    rows: dict[str, dict] = {}
    lines = [
        f"Detector Protocol of {weights.name} ({precision}) at confidence 0.10, IoU 0.50 (test splits)",
        "",
        "| Test domain | Images | Boxes | Box R | Correct R | Matched Acc | HP Err | Correct F1 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    try:
        confusable = _confusable(task)
        for domain, export in exports.items():
            m = evaluate_weights(weights, export, confusable, imgsz=imgsz, precision=precision)
            images = len(list((export / "images" / "test").glob("*.jpg")))
            rows[domain] = {"export": str(export), "images": images, **{k: round(v, 4) for k, v in m.row().items()},
                            "counts": m.counts}  # fmt: skip
            lines.append(
                f"| {domain} | {images} | {m.counts['gt']} | {m.box_recall:.3f} | {m.correct_recall:.3f} | "
                f"{m.matched_acc:.3f} | {m.hp_err:.3f} | {m.correct_f1:.3f} |"
            )
    except (PerceptionError, DatasetError, ValueError, KeyError) as exc:
        fail(str(exc))
    (out / "score.json").write_text(
        json.dumps({"weights": str(weights), "precision": precision, "domains": rows}, indent=2) + "\n"
    )
    table = "\n".join(lines) + "\n"
    (out / "score.md").write_text(table)
    typer.echo(table)


@app.command("quantize")
def quantize_cmd(
    weights: Path | None = typer.Option(None, "--weights", help="Default: the shipped student."),
    data: Path | None = typer.Option(
        None,
        "--data",
        help="An export whose --split images calibrate; default: render one into a temp folder.",
    ),
    split: str = typer.Option("train", "--split", help="The export's split to calibrate on."),
    images: int = typer.Option(64, "--images", min=4, help="Calibration images (the first N of the split)."),
    seed: int = typer.Option(0, "--seed", help="Export seed when --data is not given (the training seed)."),
    out: Path | None = typer.Option(None, "--out", help="Default: the weights' sidecar, W.int8.onnx."),
    imgsz: int = typer.Option(320, "--imgsz", min=32),
    float_head: bool = typer.Option(
        True, "--float-head/--int8-head", help="Keep the detection head in float32 (the default)."
    ),
) -> None:
    """Write the int8 graph of a checkpoint (static QDQ quantization calibrated on rendered images)."""
    import tempfile

    import cv2

    from assistant.perception import (
        DEFAULT_WEIGHTS,
        Detector,
        DetectorConfig,
        PerceptionError,
        int8_graph_path,
        quantize_detector,
    )

    weights = weights or DEFAULT_WEIGHTS
    if not weights.is_file():
        fail(f"weights not found: {weights}")
    target = out or int8_graph_path(weights)
    with tempfile.TemporaryDirectory() as tmp:
        rendered = data is None
        if data is None:
            data = Path(tmp) / "calibration"
            _export(data, _dataset_config(images, seed, "1,0,0"))
        files = sorted((data / "images" / split).glob("*.jpg"))[:images]
        if len(files) < 4:
            fail(f"{data}/images/{split} holds {len(files)} images; at least 4 are needed to calibrate")
        frames = []
        for f in files:
            bgr = cv2.imread(str(f), cv2.IMREAD_COLOR)
            if bgr is None:
                fail(f"cannot read calibration image {f}")
            frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
        try:
            detector = Detector(weights, DetectorConfig(imgsz=imgsz))
            quantize_detector(detector, frames, target, float_head=float_head)
        except (PerceptionError, OSError, ValueError) as exc:
            fail(str(exc))
        source = f"a rendered export, seed {seed}" if rendered else str(data)
    size = target.stat().st_size / 2**20
    typer.echo(f"wrote {target} ({size:.1f} MiB; calibrated on {len(frames)} {split} images of {source})")


@app.command("train")
def train_cmd(
    data: Path = typer.Option(..., "--data", help="The simulated cell's dataset export."),
    out: Path = typer.Option(Path("runs/detector"), "--out", help="Runs folder."),
    name: str = typer.Option("student", "--name"),
    model: str = typer.Option(
        "yolo26n.yaml", "--model", help="A model yaml, or a .pt checkpoint to fine-tune."
    ),
    mode: str = typer.Option("pi_twinswap", "--mode", help="plain-renders | unpaired | pi_twinswap"),
    teacher: Path | None = typer.Option(None, "--teacher", help="Teacher weights (pi_twinswap)."),
    epochs: int = typer.Option(12, "--epochs", min=1),
    imgsz: int = typer.Option(320, "--imgsz", min=32),
    batch: int = typer.Option(8, "--batch", min=2),
    workers: int = typer.Option(1, "--workers", min=0),
    composed: int = typer.Option(100, "--composed", min=0),
    seed: int = typer.Option(0, "--seed"),
) -> None:
    """Train one detector on an export (compositing cut-and-paste pairs into OUT/composed)."""
    from assistant.perception import PerceptionError
    from assistant.twinswap import DatasetError
    from assistant.twinswap.experiment import ComparisonConfig, prepare_training_data
    from assistant.twinswap.trainer import TrainConfig, train_detector

    if mode not in ("plain-renders", "unpaired", "pi_twinswap"):
        fail(f"unknown mode {mode!r}: use plain-renders, unpaired or pi_twinswap", EXIT_USAGE)
    if mode == "pi_twinswap" and (teacher is None or not teacher.is_file()):
        fail(
            "pi_twinswap needs --teacher weights (train one with --mode unpaired --model yolo26s.yaml)",
            EXIT_USAGE,
        )
    try:
        prep = prepare_training_data(ComparisonConfig(export=data, work=out, n_composed=composed, seed=seed))
        cfg = TrainConfig(
            data=prep.real_yaml if mode == "plain-renders" else prep.mixed_yaml,
            model=model,
            mode="pi_twinswap" if mode == "pi_twinswap" else "plain",
            teacher=teacher,
            pairs=prep.pairs if mode == "pi_twinswap" else (),
            twins=prep.twins,
            epochs=epochs,
            imgsz=imgsz,
            batch=batch,
            workers=workers,
            seed=seed,
            project=out / "runs",
            name=name,
        )
        best = train_detector(cfg)
    except (PerceptionError, DatasetError, ValueError) as exc:
        fail(str(exc))
    typer.echo(f"weights: {best}")


@app.command("predict")
def predict_cmd(
    image: Path = typer.Argument(..., help="An RGB image file."),
    weights: Path | None = typer.Option(None, "--weights", help="Default: the shipped student."),
    conf: float = typer.Option(0.10, "--conf", min=0.0, max=1.0),
    imgsz: int = typer.Option(320, "--imgsz", min=32),
) -> None:
    """Print the detections of one image as JSON lines (box, class distribution, margin, energy)."""
    import cv2

    from assistant.perception import Detector, DetectorConfig, PerceptionError

    bgr = cv2.imread(str(image), cv2.IMREAD_COLOR)
    if bgr is None:
        fail(f"cannot read image {image}")
    try:
        det = Detector(weights, DetectorConfig(conf=conf, imgsz=imgsz))
        for d in det.detect(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)):
            typer.echo(d.model_dump_json())
    except PerceptionError as exc:
        fail(str(exc))


@app.command("reliability")
def reliability_cmd(
    runs: list[Path] = typer.Argument(..., help="Scored `evaluate live` folders (traces + simulator truth)."),
    out: Path = typer.Option(..., "-o", "--out", help="Reliability JSON to write."),
    task: str = _TASK,
    detector: str = typer.Option(
        "student.pt", "--detector", help="Which weights the sessions ran (recorded)."
    ),
    source: str | None = typer.Option(
        None, "--source", help="What the sessions were (default: the folders)."
    ),
) -> None:
    """Measure how far the detector's identity between look-alikes holds in their slots
    (assistant.perception.identity_reliability); the service reads the shipped file beside the student."""
    from clients.evaluation.identity_reliability import (
        IdentityReliabilityMeasureError,
        measure_identity_reliability,
    )
    from kb import load_kb
    from protocols.traces import TraceError

    kb = load_kb(task_file(task))
    try:
        result = measure_identity_reliability(runs, kb, detector=detector)
    except (IdentityReliabilityMeasureError, TraceError, OSError, KeyError) as exc:
        fail(str(exc))
    if source:
        result = result.model_copy(update={"source": source})
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(result.model_dump_json(indent=1) + "\n")
    lines = [
        "| family | detections | accuracy per part | balanced accuracy | reliability r |",
        "|---|---|---|---|---|",
    ]
    for fam in result.families:
        acc = ", ".join(f"{p} {a:.3f}" for p, a in fam.accuracy.items())
        lines.append(
            f"| {' / '.join(fam.parts)} | {fam.detections} | {acc} | {fam.balanced_accuracy:.3f} | {fam.reliability:.3f} |"
        )
    typer.echo("\n".join(lines))
    typer.echo(f"wrote {out}")


@app.command("identity")
def identity_cmd(
    sessions: list[Path] = typer.Option(
        [], "--sessions", help="Rendered operator sessions (`sim session` folders, or a folder of them)."
    ),
    data: list[Path] = typer.Option(
        [], "--data", help="Dataset exports (`sim dataset`, e.g. --pairs-frac 1)."
    ),
    test: list[Path] = typer.Option(
        [], "--test", help="Held-out rendered sessions to score the classifier on (truth boxes)."
    ),
    out: Path = typer.Option(..., "-o", "--out", help="Slot-identity file to write (.pt)."),
    task: str = _TASK,
    epochs: int = typer.Option(10, "--epochs", min=1),
    frame_step: int = typer.Option(1, "--frame-step", min=1, help="Every k-th session frame."),
    seed: int = typer.Option(0, "--seed"),
    source: str | None = typer.Option(None, "--source", help="What the training data were."),
) -> None:
    """Train the slot-identity crop classifier (assistant.perception.slot_identity) and score it on
    held-out sessions; writes OUT and OUT.json (its scores per look-alike family)."""
    from assistant.perception.slot_identity import SlotIdentityError
    from assistant.twinswap.slot_identity_training import (
        SlotIdentityTrainConfig,
        collect_crops,
        score_slot_identity,
        train_slot_identity,
    )
    from kb import load_kb

    if not sessions and not data:
        fail("give training data: --sessions and/or --data", EXIT_USAGE)
    kb = load_kb(task_file(task))
    cfg = SlotIdentityTrainConfig(epochs=epochs, seed=seed, frame_step=frame_step)
    try:
        crops = collect_crops(kb, sessions, data, cfg)
        typer.echo(f"{len(crops)} training crops")
        what = source or ", ".join(str(p) for p in [*sessions, *data])
        train_slot_identity(kb, crops, out, cfg, source=what, log=typer.echo)
        report: dict = {"weights": out.name, "source": what, "train_crops": len(crops), "test": {}}
        for folder in test:
            held = collect_crops(kb, [folder], [], SlotIdentityTrainConfig(frame_step=2), jitter=False)
            report["test"][str(folder)] = score_slot_identity(out, held)
    except (ValueError, SlotIdentityError, OSError) as exc:
        fail(str(exc))
    report_path = out.with_suffix(out.suffix + ".json")
    report_path.write_text(json.dumps(report, indent=1) + "\n")
    for folder, fams in report["test"].items():
        typer.echo(f"held out: {folder}")
        for fam, row in fams.items():
            for where in ("all", "slot"):
                r = row[where]
                ba = "-" if r["balanced_accuracy"] is None else f"{r['balanced_accuracy']:.3f}"
                acc = ", ".join(f"{p} {a:.3f} ({r['crops'][p]})" for p, a in r["accuracy"].items())
                typer.echo(f"  {fam} {where}: balanced accuracy {ba}; {acc}")
    typer.echo(f"wrote {out} and {report_path}")
