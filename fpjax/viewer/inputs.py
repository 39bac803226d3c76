"""What `fpjax view` opens: an allocation (with the part it names) and, when there is one, a plan of it;
given as files or as a run folder (`runs/NAME/`: allocation.json or *.alloc.json, plan.json or *.plan.json)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from fpjax.allocation_file import parse_allocation
from fpjax.errors import InputError
from fpjax.files import read_json
from fpjax.parts import Part
from fpjax.plan_file import PlanData, load_plan


@dataclass
class ViewInputs:
    part: Part
    allocation: dict  # parsed: airs as AIRSpec
    allocation_file: str
    plan: PlanData | None
    plan_file: str | None
    planned_solution: int | None  # the front index the plan was made from (from its `allocation` key)


def _one(folder: Path, names: list[str], patterns: list[str], what: str) -> Path | None:
    found = sorted({p for n in names for p in folder.glob(n)} | {p for g in patterns for p in folder.glob(g)})
    if len(found) > 1:
        raise InputError(str(folder), None, f"several {what} files, name one", [p.name for p in found])
    return found[0] if found else None


def run_folder_files(folder: str | Path) -> tuple[str, str | None]:
    """(allocation file, plan file or None) of a run folder."""
    folder = Path(folder)
    allocation = _one(folder, ["allocation.json"], ["*.alloc.json"], "allocation")
    if allocation is None:
        raise InputError(str(folder), None, "no allocation file in the folder (allocation.json or *.alloc.json)")
    plan = _one(folder, ["plan.json"], ["*.plan.json"], "plan")
    return str(allocation), None if plan is None else str(plan)


def _planned_solution(reference: str) -> int | None:
    """`dome.alloc.json#18` -> 18."""
    _, _, index = reference.rpartition("#")
    return int(index) if index.isdigit() else None


def load_inputs(allocation_file: str, plan_file: str | None = None) -> ViewInputs:
    from fpjax.plan_cli import open_named_part

    data = read_json(allocation_file)
    if not isinstance(data, dict):
        raise InputError(allocation_file, None, "expected a JSON object (an fpjax-allocation/1 file)")
    part = open_named_part(str(data.get("instance")), data.get("instance_file"), allocation_file, None)
    allocation = parse_allocation(data, allocation_file, part.instance)
    plan = planned = None
    if plan_file is not None:
        plan = load_plan(plan_file)
        if plan.instance != allocation["instance"]:
            raise InputError(
                plan_file,
                "instance",
                f"the allocation {allocation_file} is of {allocation['instance']!r}",
                plan.instance,
            )
        if len(plan.airs) != len(allocation["airs"]):
            raise InputError(plan_file, "airs", f"{len(plan.airs)} AIRs, the allocation has {len(allocation['airs'])}")
        planned = _planned_solution(plan.allocation)
        if planned is not None and planned >= len(allocation["solutions"]):
            raise InputError(plan_file, "allocation", f"no such solution in {allocation_file}", plan.allocation)
    return ViewInputs(part, allocation, allocation_file, plan, plan_file, planned)
