"""unified-planning problem <-> jaxpne task: through PDDL, UP's own writer and reader.

The problem goes out through UP's :class:`~unified_planning.io.PDDLWriter` (which renames what PDDL
cannot spell and remembers the renaming) and comes in through jaxpne's front end and grounder, the
same path as ``jaxpne plan DOMAIN PROBLEM``. A plan comes back as IPC text parsed by UP's
:class:`~unified_planning.io.PDDLReader` with the writer's ``get_item_named``, so action and object
names map back to the problem's own :class:`~unified_planning.plans.ActionInstance` objects.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from unified_planning.io import PDDLReader, PDDLWriter
from unified_planning.model import Problem
from unified_planning.plans import SequentialPlan

from jaxpne.grounding import load_task
from jaxpne.plans import format_ipc
from jaxpne.task import Task


@dataclass(frozen=True)
class ConvertedProblem:
    """A UP problem as a jaxpne task, with the writer that knows the PDDL names."""

    problem: Problem
    task: Task
    writer: PDDLWriter

    def to_up_plan(self, plan: list[int]) -> SequentialPlan:
        """Ground-action indices of :attr:`task` -> a UP sequential plan of :attr:`problem`."""
        reader = PDDLReader(self.problem.environment)
        text = format_ipc(self.task, plan)
        up_plan = reader.parse_plan_string(self.problem, text, self.writer.get_item_named)
        if not isinstance(up_plan, SequentialPlan):  # an IPC plan without times is sequential
            raise AssertionError(f"UP read a {type(up_plan).__name__} from a sequential plan")
        return up_plan


def task_from_problem(problem: Problem) -> ConvertedProblem:
    """Write ``problem`` as PDDL with UP's writer and load it with jaxpne's front end.

    Raises :class:`jaxpne.errors.PlanningInputError` for a construct jaxpne does not ground (which
    the engine reports as an unsupported problem) and :class:`jaxpne.errors.UnsolvableError` when a
    goal atom is not even relaxed-reachable.
    """
    writer = PDDLWriter(problem, needs_requirements=True)
    with tempfile.TemporaryDirectory(prefix="jaxpne-up-") as tmp:
        domain, prob = Path(tmp) / "domain.pddl", Path(tmp) / "problem.pddl"
        writer.write_domain(str(domain))
        writer.write_problem(str(prob))
        task = load_task(domain, prob)
    # The files are gone: keep no path to them in the task the caller sees.
    return ConvertedProblem(problem, replace(task, domain_file=None, problem_file=None), writer)
