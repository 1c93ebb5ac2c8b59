"""What the study reads off a run record (``record.json`` or a ``runs`` row) beside the database itself."""
from __future__ import annotations


def loop_cost(run: dict) -> tuple[float, int]:
    """(loop seconds, particle-steps they cover) of a record or a ``runs`` row: ``wall_s - compile_s``
    over the particle-steps since the record's ``timed_from`` (its start, or the resume from a checkpoint
    older than the timings it carries). A resumed record without ``timed_from`` (written before records
    kept the earlier legs' time) timed its last leg only, whose particle-steps it does not say: 0."""
    record = run.get("record") or run
    loop = float(run.get("wall_s") or 0.0) - float(run.get("compile_s") or 0.0)
    start = record.get("timed_from")
    if start is None and record.get("resumed_from"):
        return loop, 0
    return loop, int(run.get("particle_steps") or 0) - int((start or {}).get("particle_steps") or 0)


def integration_changes(case: str, record: dict) -> list[str]:
    """One phrase per change of time integration on a resume (record.json's ``integration_changes``):
    the claims note and the README's generated block say a mixed run is mixed, in the same words."""
    return [f"{case} was run with {c['key']} = {c['from']} to t = {c['t']:.4g}, then {c['to']}"
            for c in record.get("integration_changes") or ()]
