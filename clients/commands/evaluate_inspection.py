"""``inspect-assist evaluate inspection``: the paper's fixed-lattice evaluation.

``evaluate inspection --world gearbox --setups 60 --seed S [--policy FILE] [--lattice hard|standard|both]
--out DIR`` renders ``--setups`` lattice setups (steps 2-4 evaluated from every start view, as in the
paper), runs the one-step replay (``inspection.evaluate``) and writes, for each lattice,
``inspection.json``, ``components.json``, ``paired.json``, ``reverification.json``,
``budget_sweep.png``/``.json``, ``trials.json`` and ``tables.md``. With ``both`` (the default) the
hard lattice is the headline in ``DIR`` and the standard one goes to ``DIR/standard``; the paper's
figures are printed beside ours, labelled. Seeds: use ``--seed`` values you did not develop on for
reported numbers (the project develops on seed 0 and reports on seed 1).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import NoReturn

import typer
from rich.console import Console

app = typer.Typer()


def _fail(message: str, code: int = 1) -> NoReturn:
    Console(stderr=True, highlight=False, soft_wrap=True).print(f"error: {message}", markup=False)
    raise typer.Exit(code)


@app.command("inspection")
def inspection(
    out: Path = typer.Option(..., "--out", help="Output folder."),
    world: str = typer.Option("gearbox", "--world", help="Shipped world name or a world YAML file."),
    setups: int = typer.Option(
        60, "--setups", min=1, max=10_000, help="Lattice setups to render (22/60 evaluated)."
    ),
    seed: int = typer.Option(..., "--seed", help="Setup seed (report on seeds you did not develop on)."),
    policy: Path | None = typer.Option(
        None, "--policy", help="Learned policy JSON (default: the shipped one)."
    ),
    lattice: str = typer.Option("both", "--lattice", help="hard | standard | both (hard is the headline)."),
    hard: bool = typer.Option(False, "--hard", help="Same as --lattice hard."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress output."),
) -> None:
    """One-step lattice replay: baselines, INSPECT, oracle, ablations, paired gains, re-verification."""
    from clients.sim import WorldValidationError, default_world_path, load_world

    which = "hard" if hard else lattice
    if which not in ("hard", "standard", "both"):
        _fail(f"--lattice must be hard, standard or both, got {lattice!r}", 2)
    path = Path(world) if world.endswith((".yaml", ".yml")) else default_world_path(world)
    if not path.is_file():
        _fail(f"no world {world!r} ({path} does not exist)", 2)
    try:
        w = load_world(path)
    except WorldValidationError as exc:
        _fail(str(exc.errors[0]), 1)
    from inspection.policy_loader import PolicyLoadError, load_preferences

    try:
        prefs, source = load_preferences(w.kb, policy)
    except PolicyLoadError as exc:
        _fail(str(exc), 1)
    from clients.inspection_replay import LivePathAnalyzer

    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _fail(f"cannot write to {out}: {exc.strerror or exc}")
    console = Console(highlight=False, soft_wrap=True)
    err = Console(stderr=True, highlight=False, soft_wrap=True)
    analyze = LivePathAnalyzer(w.kb)
    runs = [("hard", out), ("standard", out / "standard")] if which == "both" else [(which, out)]
    headline = None
    for name, where in runs:
        t0 = time.perf_counter()
        report = _run_one(w, name, where, setups, seed, prefs, source, analyze, quiet, err)
        if headline is None:
            headline = report
        if not quiet:
            err.print(f"{name} lattice done in {time.perf_counter() - t0:.0f} s -> {where}", markup=False)
        console.print((where / "tables.md").read_text(), markup=False)
    assert headline is not None


def _run_one(world, name, where: Path, setups: int, seed: int, prefs, source: str, analyze, quiet: bool, err):
    from clients.inspection_replay import setups_from_lattice
    from clients.sim.lattice import LatticeConfig, run_lattice
    from clients.sim.lattice_report import summary_stats
    from inspection.evaluate import evaluate_lattice
    from inspection.evaluate_report import write_report

    cfg = (
        LatticeConfig.hard(world, n_setups=setups, seed=seed)
        if name == "hard"
        else LatticeConfig(n_setups=setups, seed=seed)
    )
    where.mkdir(parents=True, exist_ok=True)
    done = [0]

    def tick(n: int) -> None:
        done[0] += n
        if not quiet and done[0] % 10 == 0:
            err.print(f"  {name}: {done[0]}/{setups} setups rendered", markup=False)

    result = run_lattice(world, where / "lattice", cfg, progress=tick)
    stats = summary_stats(result)
    lattice_spec, cases = setups_from_lattice(where / "lattice")
    from inspection.visibility import LineOfSightVisibility

    report = evaluate_lattice(
        world.kb, lattice_spec, cases, analyze, prefs, visibility=LineOfSightVisibility(lattice_spec)
    )
    note = (
        f"Data: simulated {world.name} cell, {name} lattice, {setups} setups, seed {seed} "
        f"({stats['evaluated']} evaluated at steps after the first; {stats['failed_grade2']} without a grade-2 "
        f"view); grades from rendered segmentation. Policy: {source}. Paper figures: real gearbox images, human "
        "grades - a different data set, printed for shape only."
    )
    meta = {"world": world.name, "lattice": name, "setups": setups, "seed": seed, "policy": source,
            "lattice_config": {k: v for k, v in vars(cfg).items() if k != "grading"}, "lattice_stats": stats}  # fmt: skip
    write_report(report, where, f"Fixed-lattice view selection ({name} lattice, seed {seed})", note, meta)
    (where / "lattice_stats.json").write_text(json.dumps(stats, indent=1))
    return report
