"""``inspect-assist sim lattice|session|dataset|check|render``: the simulated gearbox cell.

Every command is deterministic for a seed. pybullet and the renderer are imported inside the
commands so that ``inspect-assist --help`` stays fast. Bad input (a world file that does not
validate, an unknown session, a malformed option) prints one line per problem and exits 1 (2 for
usage errors), never a traceback.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from clients.commands._output import command_group, err_console, fail, out_console

if TYPE_CHECKING:
    from clients.sim import SimWorld

app = command_group("Simulated gearbox cell: robot lattice, operator sessions, detector data.")

_WORLD_HELP = "World file (default: the shipped gearbox world)."


_console = out_console
_fail = fail


def _world(path: Path | None) -> SimWorld:
    from clients.sim import WorldValidationError, load_world

    try:
        return load_world(path)
    except WorldValidationError as exc:
        err = err_console()
        for e in exc.errors:
            err.print(str(e), markup=False)
        raise typer.Exit(1) from None


def _floats(text: str, name: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        _fail(f"--{name} must be comma-separated numbers, got {text!r}", 2)
    if not values:
        _fail(f"--{name} needs at least one value", 2)
    return values


@contextmanager
def _progress(label: str, total: int, quiet: bool) -> Iterator[callable]:  # type: ignore[valid-type]
    if quiet:
        yield lambda n: None
        return
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
               TimeRemainingColumn())  # fmt: skip
    with Progress(*columns, console=Console(stderr=True), transient=False) as progress:
        task = progress.add_task(label, total=total)
        yield lambda n: progress.advance(task, n)


@app.command("lattice")
def lattice(
    out: Path = typer.Option(..., "--out", help="Output folder (images, lattice.json, summary.md)."),
    n: int = typer.Option(60, "--n", min=1, max=100_000, help="Number of setups."),
    seed: int = typer.Option(0, "--seed", help="Random seed."),
    yaw: str = typer.Option("-45,0,45", "--yaw", help="Lattice yaw angles in degrees, comma-separated."),
    elevation: str = typer.Option(
        "30,60", "--elevation", help="Lattice elevations in degrees, comma-separated."
    ),
    distance: float = typer.Option(0.45, "--distance", min=0.05, max=5.0, help="Camera distance in metres."),
    width: int = typer.Option(320, "--width", min=16, max=4096),
    height: int = typer.Option(240, "--height", min=16, max=4096),
    masks: bool = typer.Option(False, "--masks", help="Also write uint16 instance masks per view."),
    world: Path | None = typer.Option(None, "--world", help=_WORLD_HELP),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar."),
    hard: bool = typer.Option(False, "--hard", help="The world's hard-lattice setting (lattice.hard)."),
) -> None:
    """Render N graded lattice setups; print how often each view is the best one."""
    from clients.sim import LatticeConfig, run_lattice
    from clients.sim.lattice_report import summary_rows, summary_stats, write_summary

    w = _world(world)
    try:
        make = (lambda **kw: LatticeConfig.hard(w, **kw)) if hard else LatticeConfig
        cfg = make(n_setups=n, seed=seed, yaw_deg=_floats(yaw, "yaw"),
                   elevation_deg=_floats(elevation, "elevation"), distance_m=distance, width=width,
                   height=height, save_masks=masks)  # fmt: skip
    except ValueError as exc:
        _fail(str(exc), 2)
    t0 = time.perf_counter()
    try:
        with _progress("lattice setups", n, quiet) as advance:
            result = run_lattice(w, out, cfg, progress=advance)
        write_summary(out, w, result)
    except OSError as exc:
        _fail(f"cannot write to {out}: {exc.strerror or exc}")
    elapsed = time.perf_counter() - t0
    con = _console()
    rows = summary_rows(result)
    st = summary_stats(result)
    table = Table(title=f"How often each view is the best one ({st['evaluated']} evaluated setups)")
    for col in ("view", "yaw", "elev", "best", "best %", "grade 0", "grade 1", "grade 2"):
        table.add_column(col, justify="right")
    claims = sorted({c for r in rows for c in r.best_by_claim})
    for c in claims:
        table.add_column(f"best: {c}", justify="right")
    for r in rows:
        table.add_row(r.view, f"{r.yaw_deg:g}", f"{r.elevation_deg:g}", str(r.best), f"{100 * r.best_frac:.1f}",
                      *(str(g) for g in r.grades), *(str(r.best_by_claim.get(c, 0)) for c in claims))  # fmt: skip
    con.print(table)
    con.print(
        f"setups {st['setups']} (evaluated {st['evaluated']}, with a grade-2 view {st['with_grade2']}, "
        f"re-drawn {st['redrawn']}, never grade 2 {st['failed_grade2']}); current view: utility "
        f"{st['current_view_utility']:.3f}, Verifiable@1 {st['current_view_verifiable']:.3f}",
        markup=False,
    )
    ms = sorted(result.render_ms)
    if ms:
        p50, p95 = ms[len(ms) // 2], ms[min(len(ms) - 1, int(0.95 * len(ms)))]
        con.print(f"{len(ms)} renders at {width}x{height}: p50 {p50:.1f} ms, p95 {p95:.1f} ms", markup=False)
    con.print(f"wrote {out / 'lattice.json'} and {out / 'summary.md'} in {elapsed:.1f} s", markup=False)


@app.command("session")
def session(
    name: str = typer.Argument("demo", help="Scenario name (see --list), or any name with --random."),
    out: Path = typer.Option(Path("runs/sim_sessions"), "--out", help="Sessions folder; writes OUT/NAME/."),
    seed: int = typer.Option(0, "--seed", help="Random seed (nuisance; the scenario with --random)."),
    random: bool = typer.Option(False, "--random", help="Generate a random scenario from the seed."),
    duration: float = typer.Option(
        24.0, "--duration", min=3.0, max=600.0, help="Length of a random scenario (s)."
    ),
    fps: float = typer.Option(10.0, "--fps", min=0.5, max=60.0),
    width: int = typer.Option(480, "--width", min=16, max=4096),
    height: int = typer.Option(360, "--height", min=16, max=4096),
    list_: bool = typer.Option(False, "--list", help="List the named scenarios and exit."),
    world: Path | None = typer.Option(None, "--world", help=_WORLD_HELP),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar."),
) -> None:
    """Render an operator session: frames, poses, audio.wav, annotations and per-frame truth."""
    from clients.sim import (
        SessionConfig,
        UnknownScenarioError,
        WorldValidationError,
        load_scenarios,
        random_scenario,
        render_session,
    )
    from clients.sim._audio import AudioError

    w = _world(world)
    try:
        scenarios = load_scenarios(w)
    except WorldValidationError as exc:
        for e in exc.errors:
            err_console().print(str(e), markup=False)
        raise typer.Exit(1) from None
    con = _console()
    if list_:
        for sname, sc in scenarios.items():
            con.print(f"{sname}: {sc.duration_s:.1f} s - {sc.description}", markup=False)
        return
    cfg = SessionConfig(fps=fps, width=width, height=height, seed=seed)
    is_random = random or name.startswith("random")
    if not is_random and name not in scenarios:
        _fail(
            f"unknown session {name!r} (named sessions: {', '.join(sorted(scenarios)) or 'none'}; or use --random)",
            2,
        )
    length = random_scenario(w, seed, duration).duration_s if is_random else scenarios[name].duration_s
    t0 = time.perf_counter()
    try:
        with _progress(f"session {name}", max(1, round(length * fps)), quiet) as advance:
            summary = render_session(name, out, seed, world=w, random=is_random, duration_s=duration, config=cfg,
                                     progress=advance)  # fmt: skip
    except (UnknownScenarioError, AudioError) as exc:
        _fail(str(exc))
    except OSError as exc:
        _fail(f"cannot write to {out}: {exc.strerror or exc}")
    elapsed = time.perf_counter() - t0
    if summary.missing_audio:
        con.print(f"warning: no WAV for {', '.join(summary.missing_audio)} (clients/sim/audio/manifest.json)",
                  markup=False)  # fmt: skip
    con.print(
        f"wrote {summary.out}: {summary.frames} frames ({summary.duration_s:.1f} s at {fps:g} fps), "
        f"{summary.annotations} annotations, audio {'yes' if summary.audio else 'no'}, in {elapsed:.1f} s",
        markup=False,
    )


@app.command("dataset")
def dataset(
    out: Path = typer.Option(..., "--out", help="Dataset folder (data.yaml, images, labels, masks, meta)."),
    n: int = typer.Option(200, "--n", min=1, max=1_000_000, help="Number of images."),
    seed: int = typer.Option(0, "--seed"),
    pairs_frac: float = typer.Option(
        0.3, "--pairs-frac", min=0.0, max=1.0, help="Share of swap-pair scenes."
    ),
    test_confusable_frac: float = typer.Option(
        0.7, "--test-confusable-frac", min=0.0, max=1.0, help="Share of swap-pair scenes in the test split."
    ),
    val_frac: float = typer.Option(0.1, "--val-frac", min=0.0, max=1.0),
    test_frac: float = typer.Option(0.1, "--test-frac", min=0.0, max=1.0),
    width: int = typer.Option(320, "--width", min=16, max=4096),
    height: int = typer.Option(240, "--height", min=16, max=4096),
    min_pixels: int = typer.Option(30, "--min-pixels", min=1, help="Skip parts with fewer visible pixels."),
    domain: str = typer.Option(
        "same", "--domain", help="same (training renderer settings) or shifted (held-out nuisances)."
    ),
    world: Path | None = typer.Option(None, "--world", help=_WORLD_HELP),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar."),
) -> None:
    """Export YOLO detector data with paired identity-swapped renders (for PI-TwinSwap)."""
    from clients.sim import DatasetConfig, export_dataset

    w = _world(world)
    try:
        cfg = DatasetConfig(n_images=n, seed=seed, width=width, height=height, pairs_frac=pairs_frac,
                            test_confusable_frac=test_confusable_frac, min_pixels=min_pixels, domain=domain,
                            split_fracs=(1.0 - val_frac - test_frac, val_frac, test_frac))  # fmt: skip
    except ValueError as exc:
        _fail(str(exc), 2)
    t0 = time.perf_counter()
    try:
        with _progress("images", n, quiet) as advance:
            summary = export_dataset(w, out, cfg, progress=advance)
    except OSError as exc:
        _fail(f"cannot write to {out}: {exc.strerror or exc}")
    elapsed = time.perf_counter() - t0
    con = _console()
    split_text = ", ".join(f"{k} {v} ({summary.pairs[k]} pairs)" for k, v in summary.images.items())
    con.print(f"wrote {out}: {split_text}; {summary.labels} boxes in {elapsed:.1f} s "
              f"({60 * n / max(elapsed, 1e-9):.0f} images/min)", markup=False)  # fmt: skip


@app.command("check")
def check(
    files: list[Path] = typer.Argument(None, help="World files (default: the shipped gearbox world)."),
) -> None:
    """Validate world files against their KB, and their session scenarios; one line per problem."""
    from clients.sim import WorldValidationError, default_world_path, load_scenarios, load_world

    con = _console()
    failed = False
    for path in files or [default_world_path()]:
        try:
            w = load_world(path)
            scenarios = load_scenarios(w)
        except WorldValidationError as exc:
            failed = True
            for e in exc.errors:
                con.print(str(e), markup=False)
            continue
        con.print(f"{path}: ok - world {w.name!r} for task {w.kb.task!r}: {len(w.spec.parts)} parts, "
                  f"{len(w.spec.claims)} claims with reveal regions, {len(scenarios)} sessions", markup=False)  # fmt: skip
    raise typer.Exit(1 if failed else 0)


@app.command("render")
def render(
    out: Path = typer.Option(..., "--out", help="PNG file to write."),
    state: str = typer.Option(
        "", "--state", help="part=state pairs, comma-separated (e.g. housing_t5=placed)."
    ),
    yaw: float = typer.Option(0.0, "--yaw"),
    elevation: float = typer.Option(45.0, "--elevation", min=-89.0, max=89.0),
    distance: float = typer.Option(0.45, "--distance", min=0.05, max=5.0),
    width: int = typer.Option(640, "--width", min=16, max=4096),
    height: int = typer.Option(480, "--height", min=16, max=4096),
    world: Path | None = typer.Option(None, "--world", help=_WORLD_HELP),
) -> None:
    """Render one view of an assembly state and print its role visibility and grades."""
    import cv2

    from clients.sim import AssemblyState, CameraSpec, Renderer, SimStateError, grade_claim

    if out.suffix.lower() not in (".png", ".jpg", ".jpeg"):
        _fail(f"--out must be a .png or .jpg file, got {out.name!r}", 2)
    w = _world(world)
    parts: dict[str, str] = {}
    for item in (s.strip() for s in state.split(",") if s.strip()):
        if "=" not in item:
            _fail(f"--state entries must look like part=state, got {item!r}", 2)
        k, v = item.split("=", 1)
        parts[k.strip()] = v.strip()
    try:
        with Renderer(w, width, height) as renderer:
            cam = CameraSpec.orbit(
                yaw, elevation, distance, target=w.spec.look_at, fov_deg=w.spec.camera.fov_deg
            )
            res = renderer.render(AssemblyState(parts=parts), cam)
    except SimStateError as exc:
        _fail(str(exc))
    if not cv2.imwrite(str(out), res.rgb[:, :, ::-1]):
        _fail(f"cannot write image {out}")
    con = _console()
    for claim, vis in res.role_visibility.items():
        g = grade_claim(w.kb.claim(claim), vis)
        roles = ", ".join(f"{r} {v:.2f}" for r, v in vis.items())
        con.print(f"{claim}: grade {g.grade} ({roles})", markup=False)
    con.print(f"wrote {out}", markup=False)


@app.command("corpus")
def corpus(
    out: Path = typer.Option(..., "--out", help="Corpus folder: OUT/traces/*.mcap, OUT/sessions/ (truth)."),
    sessions: int = typer.Option(10, "--sessions", min=1, max=10000, help="Number of sessions."),
    seed: int = typer.Option(0, "--seed", min=0, help="Corpus seed; session i uses seed SEED*1000+i."),
    duration: float = typer.Option(50.0, "--duration", min=15.0, max=600.0, help="Session length (s)."),
    fps: float = typer.Option(5.0, "--fps", min=0.5, max=60.0),
    speed: float = typer.Option(2.0, "--speed", min=0.0, max=50.0, help="Stream speed-up (0: unpaced)."),
    task: str | None = typer.Option(
        None, "--task", help="Task KB the service runs: shipped name or file (default: the world's)."
    ),
    world: Path | None = typer.Option(None, "--world", help=_WORLD_HELP),
    quiet: bool = typer.Option(False, "--quiet", help="No progress lines."),
) -> None:
    """Render evidence-seeking operator sessions and stream each through the real service."""
    from clients.commands._task import task_file as resolve_task_option
    from clients.sim.corpus import CorpusConfig, make_corpus

    w = _world(world)
    task_file = resolve_task_option(task, default=w.kb.task)
    if not task_file.is_file():
        _fail(f"no task file {task_file}", 2)
    cfg = CorpusConfig(sessions=sessions, seed=seed, duration_s=duration, fps=fps, speed=speed)
    err = Console(stderr=True, highlight=False, soft_wrap=True)
    t0 = time.perf_counter()
    try:
        summary = make_corpus(w, task_file, cfg, out, None if quiet else lambda s: err.print(s, markup=False))
    except (OSError, RuntimeError) as exc:
        _fail(str(exc))
    _console().print(
        f"wrote {len(summary.traces)} traces to {summary.out / 'traces'} in {time.perf_counter() - t0:.0f} s",
        markup=False,
    )
