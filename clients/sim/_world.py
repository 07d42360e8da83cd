"""Loading a world file and checking it against its task KB.

Every problem is collected (not just the first) as a :class:`WorldError` naming the file and the
field path, e.g. ``gearbox.yaml: claims.cover_seated.reveal.gap_visibility[0].region: ...``. The
checks against the KB are what make a world file trustworthy as ground truth: every KB part has
geometry, every role of every clause of a step claim has at least one reveal region, and every
reveal region resolves for the claim's part *and its confusable twins* (the identity
counterfactual puts the twin in the slot, and its detail must be scored the same way).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from clients.sim._schema import ABSENT, FeatureRegion, MeshShape, PartSpec, RegionSpec, WorldFile
from kb import KBValidationError, TaskKB, load_kb, shipped_task
from protocols.datafile import DataFileError, DataFileProblem, read_mapping, validate_mapping

__all__ = ["IN_HAND", "SimWorld", "WorldError", "WorldValidationError", "default_world_path", "load_world"]

IN_HAND = "in_hand"  # reserved state: the part is held, its world pose is given by the AssemblyState
_WORLDS_DIR = Path(__file__).parent / "worlds"


WorldError = DataFileProblem  # one problem in one file at one field path


class WorldValidationError(DataFileError):
    """A world file failed to parse or to match its KB; ``errors`` holds one entry per problem."""


def default_world_path(name: str = "gearbox") -> Path:
    """Path of a world shipped in ``clients/sim/worlds`` (``gearbox`` -> ``worlds/gearbox.yaml``)."""
    return _WORLDS_DIR / f"{name}.yaml"


@dataclass(frozen=True)
class SimWorld:
    """A validated world file together with the KB it matches."""

    spec: WorldFile
    kb: TaskKB
    path: Path

    @property
    def name(self) -> str:
        return self.spec.world

    @cached_property
    def part_ids(self) -> list[str]:
        """Part ids in KB order (the detector's class order)."""
        return [p.id for p in self.kb.parts]

    def part(self, part_id: str) -> PartSpec:
        return self.spec.parts[part_id]

    def states(self, part_id: str) -> list[str]:
        return list(self.spec.parts[part_id].states)

    def twins(self, part_id: str) -> list[str]:
        """Confusable twins of a part (KB ``confusable_with``) that have geometry."""
        return [t for t in self.kb.part(part_id).confusable_with if t in self.spec.parts]

    @cached_property
    def reveal_claims(self) -> list[str]:
        """Claims with reveal regions, step claims first in step order."""
        ordered = [c for c in self.kb.step_claims() if c in self.spec.claims]
        return ordered + [c for c in self.spec.claims if c not in ordered]

    def claim_part(self, claim_id: str, entity: str = "part") -> str | None:
        return self.kb.claim(claim_id).entities.get(entity)

    def mesh_path(self, shape: MeshShape) -> Path:
        return (self.path.parent / shape.file).resolve()

    def claim_holds(self, claim_id: str, parts: Mapping[str, str]) -> bool:
        """Ground truth: is the claim true when parts are in these states (world file ``holds``)?"""
        return self._condition_met(claim_id, self.spec.claims[claim_id].holds, parts)

    def refuting_clauses(self, claim_id: str, parts: Mapping[str, str]) -> tuple[str, ...]:
        """The claim's clauses that are false when parts are in these states (world ``refuted_by``)."""
        return tuple(
            clause
            for clause, conditions in self.spec.claims[claim_id].refuted_by.items()
            if any(self._condition_met(claim_id, cond, parts) for cond in conditions)
        )

    def _condition_met(
        self, claim_id: str, condition: Mapping[str, list[str]], parts: Mapping[str, str]
    ) -> bool:
        """Every entity of the claim in one of its listed states (``twin``: some confusable twin of
        the claim's part is)."""
        entities = self.kb.claim(claim_id).entities

        def state_in(entity: str, states: list[str]) -> bool:
            if entity == "twin":
                main = entities.get("part")
                return main is not None and any(parts.get(t, ABSENT) in states for t in self.twins(main))
            return parts.get(entities[entity], ABSENT) in states

        return all(state_in(e, st) for e, st in condition.items())

    def region(self, attach_part: str | None, name: str) -> RegionSpec:
        """A named region of a part, or of the world when ``attach_part`` is None."""
        if attach_part is None:
            return self.spec.world_regions[name]
        return self.spec.parts[attach_part].regions[name]


# -- loading ---------------------------------------------------------------------------------------
def _resolve_kb_path(ref: str, world_file: Path) -> Path:
    candidate = Path(ref)
    if candidate.suffix in {".yaml", ".yml"}:
        return candidate if candidate.is_absolute() else (world_file.parent / candidate).resolve()
    return shipped_task(ref)


def load_world(path: str | Path | None = None, kb: TaskKB | None = None) -> SimWorld:
    """Load and validate a world file (default: the shipped gearbox world).

    ``kb`` overrides the KB named by the file (useful when the caller already loaded it).
    Raises :class:`WorldValidationError` with every problem found.
    """
    path = Path(path) if path is not None else default_world_path()
    try:
        data = read_mapping(path)
    except DataFileError as exc:
        raise WorldValidationError(exc.errors) from None
    return parse_world(data, path, kb=kb)


def parse_world(data: object, path: Path, kb: TaskKB | None = None) -> SimWorld:
    file = str(path)
    try:
        spec = validate_mapping(WorldFile, data, file)
    except DataFileError as exc:
        raise WorldValidationError(exc.errors) from None
    if kb is None:
        kb_path = _resolve_kb_path(spec.kb, path)
        try:
            kb = load_kb(kb_path)
        except KBValidationError as exc:
            raise WorldValidationError(
                [WorldError(file, "kb", f"the task KB {spec.kb!r} does not load: {e}") for e in exc.errors]
            ) from None
    errors = _check_against_kb(spec, kb, path)
    if errors:
        raise WorldValidationError(errors)
    return SimWorld(spec=spec, kb=kb, path=path.resolve())


def _check_against_kb(spec: WorldFile, kb: TaskKB, path: Path) -> list[WorldError]:
    file = str(path)
    errors: list[WorldError] = []

    def err(where: str, message: str) -> None:
        errors.append(WorldError(file, where, message))

    if spec.kb != kb.task and Path(spec.kb).stem != kb.task:
        err("kb", f"names task {spec.kb!r} but the KB is task {kb.task!r}")
    kb_parts = {p.id for p in kb.parts}
    for pid in kb.parts:
        if pid.id not in spec.parts:
            err("parts", f"KB part {pid.id!r} has no geometry in the world file")
    for pid, part in spec.parts.items():
        where = f"parts.{pid}"
        if pid not in kb_parts:
            err(where, f"part {pid!r} is not a part of KB task {kb.task!r}")
        for reserved in (ABSENT, IN_HAND):
            if reserved in part.states:
                err(f"{where}.states.{reserved}", f"{reserved!r} is implicit and cannot be given a pose")
        named = {s.name: s for s in part.shapes if s.name is not None}
        for i, shape in enumerate(part.shapes):
            if isinstance(shape, MeshShape):
                mesh = (path.parent / shape.file).resolve()
                if not mesh.is_file():
                    err(f"{where}.shapes[{i}].file", f"mesh file {shape.file!r} not found")
        for rname, region in part.regions.items():
            if isinstance(region, FeatureRegion):
                target = named.get(region.shape)
                if target is None:
                    err(f"{where}.regions.{rname}.shape", f"no shape named {region.shape!r} in part {pid!r}")
                elif target.type not in ("teeth", "holes"):
                    err(
                        f"{where}.regions.{rname}.shape",
                        f"shape {region.shape!r} is a {target.type}, features need teeth or holes",
                    )
    for rname, region in spec.world_regions.items():
        if isinstance(region, FeatureRegion):
            err(f"world_regions.{rname}", "features regions must belong to a part")

    step_claims = set(kb.step_claims())
    for cid in sorted(step_claims - set(spec.claims)):
        err("claims", f"step claim {cid!r} has no reveal regions in the world file")
    for cid, creveal in spec.claims.items():
        where = f"claims.{cid}"
        if not kb.has_claim(cid):
            err(where, f"claim {cid!r} is not in KB task {kb.task!r}")
            continue
        claim = kb.claim(cid)
        entities = dict(claim.entities)
        main = entities.get("part")
        if main is None or main not in spec.parts:
            err(where, f"claim {cid!r} needs a 'part' entity with geometry")
            continue
        main_family = [main, *[t for t in kb.part(main).confusable_with if t in spec.parts]]
        main_states = {ABSENT, *spec.parts[main].states}
        for entity, states in creveal.holds.items():
            ent_part = entities.get(entity)
            if ent_part is None:
                err(f"{where}.holds.{entity}", f"claim {cid!r} has no entity {entity!r}")
                continue
            for j, st in enumerate(states):
                if st != ABSENT and st not in spec.parts[ent_part].states:
                    err(f"{where}.holds.{entity}[{j}]", f"part {ent_part!r} has no state {st!r}")
        clause_names = {c.name for c in claim.clauses}
        for clause, conditions in creveal.refuted_by.items():
            if clause not in clause_names:
                err(f"{where}.refuted_by.{clause}", f"claim {cid!r} has no clause {clause!r}")
            for k, cond in enumerate(conditions):
                cwhere = f"{where}.refuted_by.{clause}[{k}]"
                if not cond:
                    err(cwhere, "a condition needs at least one entity")
                for entity, states in cond.items():
                    if entity == "twin":
                        owners = main_family[1:]
                        if not owners:
                            err(f"{cwhere}.twin", f"part {main!r} has no confusable twin with geometry")
                    elif entity in entities and entities[entity] in spec.parts:
                        owners = [entities[entity]]
                    else:
                        err(f"{cwhere}.{entity}", f"claim {cid!r} has no entity {entity!r} with geometry")
                        continue
                    for j, st in enumerate(states):
                        if st != ABSENT and not any(st in spec.parts[o].states for o in owners):
                            err(f"{cwhere}.{entity}[{j}]", f"{' / '.join(owners)} has no state {st!r}")
        sample = creveal.sample
        for key in ("supported", "contradicted"):
            for j, st in enumerate(getattr(sample, key)):
                if st not in main_states:
                    err(f"{where}.sample.{key}[{j}]", f"part {main!r} has no state {st!r}")
        if sample.twin_state is not None:
            twins = main_family[1:]
            if not twins:
                err(f"{where}.sample.twin_state", f"part {main!r} has no confusable twin with geometry")
            for twin in twins:
                if sample.twin_state not in spec.parts[twin].states:
                    err(f"{where}.sample.twin_state", f"twin {twin!r} has no state {sample.twin_state!r}")
        needed = [r for clause in claim.clauses for r in clause.roles] if cid in step_claims else []
        for role in dict.fromkeys(needed):
            if not creveal.reveal.get(role):
                err(f"{where}.reveal", f"role {role!r} of claim {cid!r} has no reveal region")
        for role, refs in creveal.reveal.items():
            if role not in kb.roles:
                err(f"{where}.reveal.{role}", f"role {role!r} is not in the KB's roles")
            elif role not in claim.roles():
                err(f"{where}.reveal.{role}", f"role {role!r} is not used by claim {cid!r}")
            for j, ref in enumerate(refs):
                rwhere = f"{where}.reveal.{role}[{j}]"
                if ref.attach == "world":
                    owners: list[str | None] = [None]
                elif ref.attach in entities:
                    ent = entities[ref.attach]
                    owners = [ent, *[t for t in kb.part(ent).confusable_with if t in spec.parts]]
                elif ref.attach in spec.parts:
                    owners = [ref.attach]
                else:
                    err(
                        f"{rwhere}.attach",
                        f"{ref.attach!r} is neither an entity of claim {cid!r} "
                        "(part/target), a part id, nor 'world'",
                    )
                    continue
                for owner in owners:
                    if owner is None:
                        if ref.region not in spec.world_regions:
                            err(f"{rwhere}.region", f"no world region {ref.region!r}")
                    elif owner not in spec.parts:
                        err(f"{rwhere}.attach", f"part {owner!r} has no geometry")
                    elif ref.region not in spec.parts[owner].regions:
                        err(f"{rwhere}.region", f"part {owner!r} has no region {ref.region!r}")
                for k, st in enumerate(ref.when or []):
                    if all(st != ABSENT and st not in spec.parts[p].states for p in main_family):
                        err(f"{rwhere}.when[{k}]", f"part {main!r} has no state {st!r}")
    return errors
