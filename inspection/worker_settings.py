"""Settings of the ``inspect-assist worker`` process: defaults < file < ``INSPECT_*`` env < flags.

Built with :func:`protocols.settings.load_settings`, like the assistant service. Short environment
names: ``INSPECT_SITE``, ``INSPECT_ROBOT_ID``, ``INSPECT_ROBOT``, ``INSPECT_POLICY``,
``INSPECT_ZENOH_CONNECT`` and ``INSPECT_ZENOH_LISTEN`` (comma-separated); any field also as
``INSPECT_<SECTION>__<FIELD>`` (e.g. ``INSPECT_SELECTION__TAU_VIEW``). The default Zenoh section
connects in client mode to the site router on loopback.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import ClassVar, Literal

from pydantic import Field

from inspection.selection import SelectionConfig
from inspection.visibility import LineOfSightConfig
from inspection.worker import WorkerConfig
from protocols import DEFAULT_PREFIX, DEFAULT_ZENOH_ENDPOINT, ZenohConfig
from protocols.settings import Settings

__all__ = ["WORKER_ENV_VARS", "WorkerSettings"]

WORKER_ENV_VARS: Mapping[str, str] = {
    "INSPECT_SITE": "site",
    "INSPECT_ROBOT_ID": "robot_id",
    "INSPECT_ROBOT": "robot",
    "INSPECT_POLICY": "policy",
    "INSPECT_ZENOH_CONNECT": "zenoh.connect",
    "INSPECT_ZENOH_LISTEN": "zenoh.listen",
}


class WorkerSettings(Settings):
    env_aliases: ClassVar[Mapping[str, str]] = WORKER_ENV_VARS

    site: str = "local"
    robot_id: str = "robot-1"
    robot: Literal["sim", "none"] = "sim"
    policy: Path | None = None  # None: the shipped policy, else the KB prior
    task: str = "gearbox"  # shipped task name or a task file
    prefix: str = DEFAULT_PREFIX
    lattice: Path | None = None  # LatticeSpec JSON for --robot none (default: the reference grid)
    metrics_port: int | None = Field(default=None, ge=0, le=65535)
    queue_size: int = Field(default=64, ge=1)
    history_s: float = Field(default=60.0, gt=0.0)
    verify_timeout_s: float = Field(default=10.0, gt=0.0)
    handled_file: Path | None = None  # journal of handled deficits: a restart does not repeat them
    sim_step: str | None = None
    sim_seed: int = 0
    sim_state: Path | None = None  # --robot sim: an assembly state JSON to render instead of a drawn setup
    zenoh: ZenohConfig = Field(
        default_factory=lambda: ZenohConfig(
            mode="client", connect=[DEFAULT_ZENOH_ENDPOINT], late_joiner_samples=16
        )
    )
    selection: SelectionConfig = Field(default_factory=SelectionConfig)
    # the workpiece envelope and z-buffer of the line-of-sight prediction (inspection.visibility)
    line_of_sight: LineOfSightConfig = Field(default_factory=LineOfSightConfig)

    def worker_config(self) -> WorkerConfig:
        return WorkerConfig(
            site=self.site,
            robot_id=self.robot_id,
            prefix=self.prefix,
            queue_size=self.queue_size,
            history_s=self.history_s,
            verify_timeout_s=self.verify_timeout_s,
            handled_file=self.handled_file,
            selection=self.selection,
            line_of_sight=self.line_of_sight,
        )
