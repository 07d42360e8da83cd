"""``inspect-assist detector state-reliability``: how far the slot-identity state head reads right
from each camera elevation (``assistant.perception.state_reliability``)."""

from __future__ import annotations

from pathlib import Path

import typer

from clients.commands._output import fail

__all__ = ["register"]


def state_reliability_cmd(
    sessions: list[Path] = typer.Argument(
        ..., help="Rendered sessions (`sim session` folders, a folder of them, or `evaluate live` runs)."
    ),
    out: Path = typer.Option(..., "-o", "--out", help="State reliability JSON to write."),
    weights: Path | None = typer.Option(
        None, "--slot-identity", help="Slot-identity file to measure (default: the shipped one)."
    ),
    band_deg: float = typer.Option(10.0, "--band-deg", min=1.0, max=90.0, help="Width of an elevation band."),
    min_samples: int = typer.Option(
        30, "--min-samples", min=1, help="Crops of each outcome a band needs for its own r."
    ),
    frame_step: int = typer.Option(1, "--frame-step", min=1, help="Read every n-th frame."),
    source: str | None = typer.Option(
        None, "--source", help="What the sessions were (default: the folders)."
    ),
) -> None:
    """Measure the state head's balanced accuracy and reliability r per elevation band on rendered
    sessions' truth boxes; the service reads the shipped file beside the classifier."""
    from assistant.perception.slot_identity import (
        SlotIdentityClassifier,
        SlotIdentityConfig,
        SlotIdentityError,
    )
    from clients.evaluation.state_reliability import (
        StateMeasureError,
        StateMeasureSettings,
        measure_state_reliability,
        session_folders,
    )

    settings = StateMeasureSettings(band_deg=band_deg, min_samples=min_samples, frame_step=frame_step)
    try:
        classifier = SlotIdentityClassifier(SlotIdentityConfig(weights=weights))
        folders = session_folders(sessions)
        what = source or f"{len(folders)} rendered sessions: " + ", ".join(sorted({p.name for p in folders}))
        result = measure_state_reliability(folders, classifier, settings, source=what)
    except (SlotIdentityError, StateMeasureError, OSError) as exc:
        fail(str(exc))
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(result.model_dump_json(indent=1) + "\n")
    head = " | ".join(f"{i * band_deg:.0f}-{(i + 1) * band_deg:.0f}" for i in range(result.n_bands))
    lines = [f"| family (state) | pooled r | r per band: {head} |", "|---|---|---|"]
    for fam in result.families:
        cells = " ".join("-" if r is None else f"{r:.2f}" for r in fam.bands)
        lines.append(f"| {' / '.join(fam.parts)} ({fam.state}) | {fam.pooled:.3f} | {cells} |")
    typer.echo("\n".join(lines))
    typer.echo(f"wrote {out}")


def register(root: typer.Typer) -> None:
    from clients.commands.detector import app as detector_app

    detector_app.command("state-reliability")(state_reliability_cmd)
