"""Cross-reference validation of a task KB.

Every rule appends a :class:`KBError` with a dotted/indexed field path (``steps[1].preconditions[0]``)
so that ``inspect-assist kb check`` can print one line per problem. Weights are checked to sum to one
within ``WEIGHT_TOLERANCE`` (1e-6): both the role weights a_jq inside a clause and the clause weights
b_j of a claim (paper Eq. decidability normalises b_j, we require the file to state normalised
weights so that the numbers an author reads are the numbers used).
"""

from __future__ import annotations

from collections import Counter

from kb._schema import TaskKB
from protocols.datafile import DataFileProblem

__all__ = ["WEIGHT_TOLERANCE", "KBError", "validate_kb"]

WEIGHT_TOLERANCE = 1e-6


KBError = DataFileProblem  # one problem in one file at one field path


def validate_kb(kb: TaskKB, file: str = "<memory>") -> list[KBError]:
    errors: list[KBError] = []

    def err(path: str, message: str) -> None:
        errors.append(KBError(file, path, message))

    roles = set(kb.roles)
    _duplicates(kb.roles, "roles", "role", err)
    _duplicates([p.id for p in kb.parts], "parts", "part id", err)
    _duplicates([s.id for s in kb.steps], "steps", "step id", err)
    _duplicates([c.id for c in kb.claims], "claims", "claim id", err)
    part_ids = {p.id for p in kb.parts}
    step_ids = {s.id for s in kb.steps}
    claim_ids = {c.id for c in kb.claims}
    families = set(kb.counterfactual_families)

    for key in kb.role_descriptions:
        if key not in roles:
            err(f"role_descriptions.{key}", f"role {key!r} is not in the task's roles")
    for key in kb.role_cues:
        if key not in roles:
            err(f"role_cues.{key}", f"role {key!r} is not in the task's roles")

    for i, part in enumerate(kb.parts):
        for j, other in enumerate(part.confusable_with):
            if other not in part_ids:
                err(f"parts[{i}].confusable_with[{j}]", f"unknown part id {other!r}")
            elif other == part.id:
                err(f"parts[{i}].confusable_with[{j}]", "a part cannot be confusable with itself")

    for i, step in enumerate(kb.steps):
        if not step.claims:
            err(f"steps[{i}].claims", f"step {step.id!r} has no claims")
        for j, pre in enumerate(step.preconditions):
            if pre not in step_ids:
                err(f"steps[{i}].preconditions[{j}]", f"unknown step id {pre!r}")
        for j, cid in enumerate(step.claims):
            if cid not in claim_ids:
                err(f"steps[{i}].claims[{j}]", f"unknown claim id {cid!r}")
        for j, pid in enumerate(step.parts):
            if pid not in part_ids:
                err(f"steps[{i}].parts[{j}]", f"unknown part id {pid!r}")

    for path, message in _precondition_cycles(kb):
        err(path, message)

    for i, claim in enumerate(kb.claims):
        base = f"claims[{i}]"
        for name, pid in claim.entities.items():
            if pid not in part_ids:
                err(f"{base}.entities.{name}", f"unknown part id {pid!r}")
        if claim.slot is not None and "target" not in claim.entities:
            err(f"{base}.slot", "a slot position needs a target entity (the part it is a slot of)")
        total = sum(c.weight for c in claim.clauses)
        if abs(total - 1.0) > WEIGHT_TOLERANCE:
            err(f"{base}.clauses", f"clause weights sum to {total:.6g}, not 1")
        _duplicates([c.name for c in claim.clauses], f"{base}.clauses", "clause name", err)
        for j, clause in enumerate(claim.clauses):
            cpath = f"{base}.clauses[{j}]"
            rsum = sum(clause.roles.values())
            if abs(rsum - 1.0) > WEIGHT_TOLERANCE:
                err(f"{cpath}.roles", f"role weights of clause {clause.name!r} sum to {rsum:.6g}, not 1")
            for role, w in clause.roles.items():
                if role not in roles:
                    err(f"{cpath}.roles.{role}", f"role {role!r} is not in the task's roles")
                if w < 0:
                    err(f"{cpath}.roles.{role}", "role weight must be non-negative")
        for role, w in claim.requirement_prior.items():
            if role not in roles:
                err(f"{base}.requirement_prior.{role}", f"role {role!r} is not in the task's roles")
            if not 0.0 <= w <= 1.0:
                err(f"{base}.requirement_prior.{role}", f"prior {w} is outside [0, 1]")
        for j, cf in enumerate(claim.counterfactuals):
            cpath = f"{base}.counterfactuals[{j}]"
            if cf.family not in families:
                err(f"{cpath}.family", f"unknown counterfactual family {cf.family!r}")
            if cf.claim is None and not cf.description:
                err(cpath, "a counterfactual needs a claim id or a description")
            if cf.claim is not None and cf.claim not in claim_ids:
                err(f"{cpath}.claim", f"unknown claim id {cf.claim!r}")
            if cf.claim == claim.id:
                err(f"{cpath}.claim", "a claim cannot be its own counterfactual")

    for fam, weights in kb.counterfactual_families.items():
        for role, w in weights.items():
            if role not in roles:
                err(f"counterfactual_families.{fam}.{role}", f"role {role!r} is not in the task's roles")
            if not 0.0 <= w <= 1.0:
                err(f"counterfactual_families.{fam}.{role}", f"weight {w} is outside [0, 1]")
    return errors


def _duplicates(ids: list[str], path: str, what: str, err) -> None:
    for value, n in Counter(ids).items():
        if n > 1:
            err(path, f"duplicate {what} {value!r} ({n} times)")


def _precondition_cycles(kb: TaskKB) -> list[tuple[str, str]]:
    """Depth-first search over precondition edges; report each cycle once."""
    index = {s.id: i for i, s in enumerate(kb.steps)}
    graph = {s.id: [p for p in s.preconditions if p in index] for s in kb.steps}
    colour: dict[str, int] = dict.fromkeys(graph, 0)  # 0 new, 1 on stack, 2 done
    found: list[tuple[str, str]] = []
    reported: set[frozenset[str]] = set()

    def visit(node: str, stack: list[str]) -> None:
        colour[node] = 1
        stack.append(node)
        for nxt in graph[node]:
            if colour[nxt] == 1:
                cycle = [*stack[stack.index(nxt) :], nxt]
                key = frozenset(cycle)
                if key not in reported:
                    reported.add(key)
                    i = index[node]
                    j = kb.steps[i].preconditions.index(nxt)
                    found.append(
                        (f"steps[{i}].preconditions[{j}]", "precondition cycle: " + " -> ".join(cycle))
                    )
            elif colour[nxt] == 0:
                visit(nxt, stack)
        stack.pop()
        colour[node] = 2

    for sid in graph:
        if colour[sid] == 0:
            visit(sid, [])
    return found
