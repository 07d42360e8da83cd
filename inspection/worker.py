"""The robot inspection worker: site deficits -> view selection -> robot -> shared verifier -> result.

One worker serves one robot on one site (DESIGN.md §4, §11), over one
:class:`protocols.transport.Endpoint`:

1. it subscribes to ``<prefix>/<site>/deficit/**`` with history, so a worker that starts late still
   receives recent deficits from the assistant's late-joiner cache; deficits older than
   ``history_s`` (by their ``created_ns``) are skipped as stale; it declares its liveliness token
   ``<prefix>/<site>/alive/robot/<id>`` last, so whoever sees the token knows it is subscribed;
2. the endpoint delivers deficits one at a time through a bounded drop-oldest queue
   (``queue_size``), so a busy robot never blocks Zenoh; drops are counted;
3. the deficit's missing-role weights, role scores, counterfactual family and camera geometry feed
   :class:`~inspection.selection.ViewSelector` (never a candidate image); when the robot's camera
   has depth and the deficit says where the claim sits in its frame, each view's line of sight to
   it (:mod:`inspection.visibility`, from the robot's current depth only) goes in as well;
4. it publishes a :class:`~protocols.ViewDecision` (cached for late joiners), moves the robot
   (acquire) or keeps its view (stay), sends the image to the shared verify queryable and publishes
   the :class:`~protocols.InspectionResult`; ``defer`` asks a person instead.

Several workers on one site split the deficits by rendezvous hashing: the owner of a deficit is the
alive robot id with the largest hash of ``(deficit_id, robot id)``, so each deficit is handled once
while the workers agree on who is alive (wait for that before relying on it). A worker also skips
deficits another robot already decided (decisions are cached, so a late worker learns them too,
when they arrive before the deficit). Choice: the direction the deficit was observed from is the
deficit's object-centred camera angles when it carries them, otherwise the robot's current view.

Restarts: the late-joiner history hands a restarted worker every recent deficit again, including
those it had already handled before it died (its own cached decisions died with it). With
``handled_file`` set, each handled deficit id is appended to that file once its decision (and
result) are out, and read back at start, so a restart neither loses the deficits published while
it was down nor handles the earlier ones twice. A kill between publishing and journaling can
still repeat that one deficit (at-least-once, never lost).
"""

from __future__ import annotations

import hashlib
import logging
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram
from pydantic import BaseModel, ConfigDict, Field

from inspection.preferences import ViewPreferences
from inspection.robots import Observation, RobotAdapter, RobotError
from inspection.selection import SelectionConfig, SelectionRequest, ViewSelection, ViewSelector
from inspection.visibility import LineOfSightConfig, LineOfSightVisibility, ViewVisibility
from kb import TaskKB
from protocols import (
    DEFAULT_PREFIX,
    ClaimDeficit,
    InspectionResult,
    KeySpace,
    ProtocolError,
    VerifyReply,
    VerifyRequest,
    ViewDecision,
    ZenohConfig,
)
from protocols.transport import Endpoint, Subscription, TransportError

__all__ = [
    "HandledDeficit",
    "InspectionWorker",
    "WorkerConfig",
    "WorkerMetrics",
    "deficit_owner",
    "open_endpoint",
]

log = logging.getLogger(__name__)


def open_endpoint(config: ZenohConfig, robot_id: str, late_joiner_samples: int = 16) -> Endpoint:
    """A Zenoh endpoint for a worker; its decisions are cached, so the cache is switched on."""
    if config.late_joiner_samples == 0:
        config = config.model_copy(update={"late_joiner_samples": late_joiner_samples})
    return Endpoint.open(config, service_id=robot_id, role="robot")


class WorkerConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    site: str = Field(min_length=1)
    robot_id: str = Field(min_length=1)
    prefix: str = DEFAULT_PREFIX
    queue_size: int = Field(default=64, ge=1)  # bounded, drop-oldest deficit queue
    history_s: float = Field(default=60.0, gt=0.0)  # deficits older than this are stale (late joiners)
    verify_timeout_s: float = Field(default=10.0, gt=0.0)
    remember_deficits: int = Field(default=4096, ge=1)  # ids kept for de-duplication
    handled_file: Path | None = None  # journal of handled deficit ids, read back on restart
    selection: SelectionConfig = Field(default_factory=SelectionConfig)
    # line of sight from the robot's depth to the deficit's region (inspection.visibility); used when
    # the robot's observation has depth, the deficit a region and a posed camera, the lattice poses
    line_of_sight: LineOfSightConfig = Field(default_factory=LineOfSightConfig)


class WorkerMetrics:
    """Prometheus metrics of one worker, in its own registry (no process-global state)."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.deficits = Counter(
            "inspect_worker_deficits", "Deficits received, by outcome", ["outcome"], registry=self.registry
        )
        self.decisions = Counter(
            "inspect_worker_decisions",
            "View decisions published, by action",
            ["action"],
            registry=self.registry,
        )
        self.results = Counter(
            "inspect_worker_results",
            "Inspection results published, by state",
            ["state"],
            registry=self.registry,
        )
        self.failures = Counter(
            "inspect_worker_failures", "Robot or verifier failures, by kind", ["kind"], registry=self.registry
        )
        self.dropped = Gauge(
            "inspect_worker_dropped_deficits", "Deficits dropped by the bounded queue", registry=self.registry
        )
        self.selection_seconds = Histogram(
            "inspect_worker_selection_seconds",
            "Time of one view selection",
            buckets=(1e-4, 2e-4, 5e-4, 1e-3, 5e-3, 2e-2, 1e-1),
            registry=self.registry,
        )
        self.handle_seconds = Histogram(
            "inspect_worker_handle_seconds", "Deficit to published result", registry=self.registry
        )

    def value(self, name: str, **labels: str) -> float:
        got = self.registry.get_sample_value(name, labels or None)
        return float(got) if got is not None else 0.0


def deficit_owner(deficit_id: str, robots: set[str]) -> str:
    """Rendezvous hashing: the robot with the largest hash of (deficit, robot) owns the deficit."""
    return max(sorted(robots), key=lambda r: hashlib.sha256(f"{deficit_id}\0{r}".encode()).digest())


@dataclass(frozen=True)
class HandledDeficit:
    """What the worker did with one deficit (kept for tests and logs)."""

    deficit: ClaimDeficit
    decision: ViewDecision
    result: InspectionResult | None


class InspectionWorker:
    """Serves one site's deficits with one robot over ``endpoint`` (closed with the worker)."""

    def __init__(
        self,
        kb: TaskKB,
        preferences: ViewPreferences,
        robot: RobotAdapter,
        endpoint: Endpoint,
        config: WorkerConfig,
    ) -> None:
        self.kb = kb
        self.robot = robot
        self.config = config
        self.endpoint = endpoint
        self.keys = KeySpace(config.site, config.prefix)
        self.selector = ViewSelector(kb, preferences, robot.lattice, config.selection)
        try:
            self.visibility: LineOfSightVisibility | None = LineOfSightVisibility(
                robot.lattice, config.line_of_sight
            )
        except ValueError:  # a lattice without poses or intrinsics: select without line of sight
            self.visibility = None
        self.metrics = WorkerMetrics()
        self.handled: list[HandledDeficit] = []
        self._cond = threading.Condition()
        self._seen: OrderedDict[str, None] = OrderedDict()  # deficit ids handled or skipped here
        self._decided_elsewhere: OrderedDict[str, None] = OrderedDict()
        self._peers: set[str] = set()
        self._deficits: Subscription | None = None
        for deficit_id in self._journaled():
            self._remember(self._seen, deficit_id)

    # -- lifecycle -------------------------------------------------------------------------------
    def start(self) -> None:
        ep = self.endpoint
        ep.subscribe(self.keys.decision_subscription(), ViewDecision, self._on_decision, history=True)
        ep.watch_alive(self.keys.alive_subscription("robot"), self._on_alive)
        self._deficits = ep.subscribe(
            self.keys.deficit_subscription(), ClaimDeficit, self._on_deficit,
            history=True, queue_size=self.config.queue_size,
        )  # fmt: skip
        self.metrics.dropped.set_function(lambda: float(self._deficits.dropped if self._deficits else 0))
        ep.token(self.keys.alive("robot", self.config.robot_id))  # last: we are subscribed

    def close(self) -> None:
        self.endpoint.close()

    def __enter__(self) -> InspectionWorker:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def alive_robots(self) -> set[str]:
        """Robot ids with a liveliness token on this site, this worker included."""
        with self._cond:
            return set(self._peers) | {self.config.robot_id}

    # -- endpoint delivery threads ---------------------------------------------------------------
    def _remember(self, table: OrderedDict[str, None], key: str) -> None:
        table[key] = None
        while len(table) > self.config.remember_deficits:
            table.popitem(last=False)

    def _on_alive(self, key: str, up: bool) -> None:
        try:
            robot = self.keys.parse(key).ids[1]
        except ProtocolError:
            return
        with self._cond:
            (self._peers.add if up else self._peers.discard)(robot)

    def _on_decision(self, key: str, decision: ViewDecision) -> None:
        if decision.robot != self.config.robot_id and decision.deficit_id:
            with self._cond:
                self._remember(self._decided_elsewhere, decision.deficit_id)

    def _on_deficit(self, key: str, deficit: ClaimDeficit) -> None:
        with self._cond:
            if deficit.deficit_id in self._seen:
                self.metrics.deficits.labels("duplicate").inc()
                return
            self._remember(self._seen, deficit.deficit_id)
            elsewhere = deficit.deficit_id in self._decided_elsewhere
        self.metrics.deficits.labels("received").inc()
        age_s = (time.time_ns() - deficit.created_ns) / 1e9
        if age_s > self.config.history_s:
            self.metrics.deficits.labels("stale").inc()
            return
        if elsewhere:
            self.metrics.deficits.labels("decided_elsewhere").inc()
            return
        if deficit_owner(deficit.deficit_id, self.alive_robots()) != self.config.robot_id:
            self.metrics.deficits.labels("not_owner").inc()
            return
        try:
            done = self.handle(deficit)
        except Exception:  # one bad deficit must not stop the worker
            self.metrics.failures.labels("handler").inc()
            log.exception("handling deficit %s failed", deficit.deficit_id)
            return
        if done is not None:
            self._journal(deficit.deficit_id)
            with self._cond:
                self.handled.append(done)
                self._cond.notify_all()

    def _journaled(self) -> list[str]:
        """Deficit ids a previous run of this worker handled (the late-joiner history replays them)."""
        path = self.config.handled_file
        if path is None or not path.exists():
            return []
        return path.read_text(encoding="utf-8").split()[-self.config.remember_deficits :]

    def _journal(self, deficit_id: str) -> None:
        if self.config.handled_file is None:
            return
        try:
            with self.config.handled_file.open("a", encoding="utf-8") as f:
                f.write(deficit_id + "\n")
        except OSError as exc:
            self.metrics.failures.labels("journal").inc()
            log.warning("cannot journal deficit %s: %s", deficit_id, exc)

    def wait_handled(self, n: int, timeout_s: float) -> list[HandledDeficit]:
        """Block until ``n`` deficits are handled here or the deadline passes; the handled list."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while len(self.handled) < n:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)
            return list(self.handled)

    # -- one deficit -----------------------------------------------------------------------------
    def line_of_sight(self, deficit: ClaimDeficit, here: Observation | None) -> ViewVisibility | None:
        """Each view's predicted line of sight to the deficit's region, from the robot's depth; the
        region is drawn in the deficit's camera (None when any of these is missing)."""
        region, cam = deficit.evidence.region, deficit.camera
        if self.visibility is None or here is None or here.depth is None or region is None or cam is None:
            return None
        try:
            return self.visibility.predict(here.depth, here.camera, region, region_camera=cam)
        except ValueError as exc:  # a depth image that does not fit the camera: select without it
            self.metrics.failures.labels("line_of_sight").inc()
            log.warning("no line of sight for deficit %s: %s", deficit.deficit_id, exc)
            return None

    def request_for(self, deficit: ClaimDeficit, here: Observation | None) -> SelectionRequest:
        sight = self.line_of_sight(deficit, here)
        base = {
            "claim": deficit.claim,
            "missing_roles": deficit.missing_roles,
            "role_scores": deficit.role_scores,
            "family": deficit.counterfactual_family,
            "view_visibility": None if sight is None else sight.candidates,
            "current_visibility": None if sight is None else sight.current,
        }
        cam = deficit.camera
        if cam is not None and cam.azimuth_deg is not None and cam.elevation_deg is not None:
            return SelectionRequest(
                **base, current_yaw_deg=cam.azimuth_deg, current_elevation_deg=cam.elevation_deg
            )
        if here is None:
            raise RobotError("neither the deficit nor the robot says where the camera is")
        if here.view_id is not None:
            return SelectionRequest(**base, current_view=here.view_id)
        if here.camera.azimuth_deg is None or here.camera.elevation_deg is None:
            raise RobotError("neither the deficit nor the robot says where the camera is")
        return SelectionRequest(
            **base, current_yaw_deg=here.camera.azimuth_deg, current_elevation_deg=here.camera.elevation_deg
        )

    def handle(self, deficit: ClaimDeficit) -> HandledDeficit | None:
        t0 = time.perf_counter()
        if deficit.task != self.kb.task or not self.kb.has_claim(deficit.claim):
            self.metrics.deficits.labels("foreign_task").inc()
            log.warning(
                "deficit %s names task %s / claim %s, not ours",
                deficit.deficit_id,
                deficit.task,
                deficit.claim,
            )
            return None
        try:
            here: Observation | None = self.robot.observe()
        except RobotError as exc:  # e.g. a cell without a camera: the deficit's geometry may still do
            self.metrics.failures.labels("observe").inc()
            log.warning("robot %s cannot observe: %s", self.config.robot_id, exc)
            here = None
        try:
            req = self.request_for(deficit, here)
        except RobotError as exc:
            return self._defer_without_selection(deficit, str(exc), t0)
        with self.metrics.selection_seconds.time():
            selection = self.selector.select(req)
        decision = self._decision(deficit, selection)
        self.endpoint.put(self.keys.decision(self.config.robot_id, deficit.claim), decision, cached=True)
        self.metrics.decisions.labels(decision.action).inc()
        if decision.action == "defer":
            self.robot.ask_human(f"Please check '{deficit.claim}': {selection.reason}.")
            self.metrics.handle_seconds.observe(time.perf_counter() - t0)
            return HandledDeficit(deficit, decision, None)
        try:
            obs = here
            if decision.action == "acquire":
                assert decision.view_id is not None
                obs = self.robot.move_to_view(self.robot.lattice.view(decision.view_id))
            if obs is None:
                raise RobotError("no image of the current view")
        except RobotError as exc:
            self.metrics.failures.labels("robot").inc()
            self.robot.ask_human(f"Please check '{deficit.claim}': the robot could not do it ({exc}).")
            return HandledDeficit(deficit, decision, None)
        result = self._verify(deficit, obs)
        if result is not None:
            self.endpoint.put(self.keys.result(deficit.session, deficit.claim), result)
            self.metrics.results.labels(result.state).inc()
        self.metrics.handle_seconds.observe(time.perf_counter() - t0)
        return HandledDeficit(deficit, decision, result)

    def _defer_without_selection(self, deficit: ClaimDeficit, why: str, t0: float) -> HandledDeficit:
        decision = ViewDecision(
            robot=self.config.robot_id, session=deficit.session, claim=deficit.claim,
            deficit_id=deficit.deficit_id, action="defer", reason=why, t_ns=time.time_ns(),
        )  # fmt: skip
        self.endpoint.put(self.keys.decision(self.config.robot_id, deficit.claim), decision, cached=True)
        self.metrics.decisions.labels("defer").inc()
        self.robot.ask_human(f"Please check '{deficit.claim}': {why}.")
        self.metrics.handle_seconds.observe(time.perf_counter() - t0)
        return HandledDeficit(deficit, decision, None)

    def _decision(self, deficit: ClaimDeficit, selection: ViewSelection) -> ViewDecision:
        ids = self.selector.candidates.ids
        view = self.robot.lattice.view(selection.view_id) if selection.view_id else None
        return ViewDecision(
            robot=self.config.robot_id,
            session=deficit.session,
            claim=deficit.claim,
            deficit_id=deficit.deficit_id,
            action=selection.action,
            view_id=selection.view_id,
            view_pose=view.pose if view else None,
            scores=selection.score_map(ids),
            decidability=selection.decidability_map(ids),
            reason=selection.reason,
            t_ns=time.time_ns(),
        )

    def _verify(self, deficit: ClaimDeficit, obs: Observation) -> InspectionResult | None:
        request = VerifyRequest(
            task=deficit.task,
            claim=deficit.claim,
            image=obs.jpeg,
            camera=obs.camera,
            prerequisites_verified=deficit.prerequisites_verified,
            view_id=obs.view_id,
            t_ns=obs.t_ns or time.time_ns(),
        )
        try:
            replies = self.endpoint.query(
                self.keys.verify(), request, VerifyReply, timeout_s=self.config.verify_timeout_s
            )
        except TransportError as exc:
            replies = []
            log.warning("verify query for %s failed: %s", deficit.deficit_id, exc)
        reply = next((r.value for r in replies if r.value is not None), None)
        if reply is None:
            self.metrics.failures.labels("verify").inc()
            errors = "; ".join(r.error or "" for r in replies) or "no reply"
            log.warning("verify query for %s got no verdict: %s", deficit.deficit_id, errors)
            return None
        return InspectionResult(
            claim=reply.claim,
            state=reply.state,
            g_plus=reply.g_plus,
            g_minus=reply.g_minus,
            margin=reply.margin,
            missing_roles=reply.missing_roles,
            admissible=reply.admissible,
            session=deficit.session,
            robot=self.config.robot_id,
            view_id=obs.view_id,
            deficit_id=deficit.deficit_id,
            t_ns=time.time_ns(),
            camera=obs.camera,
        )
