"""unified-planning problem <-> jaxpne task: through PDDL, UP's own writer and reader.

The problem goes out through UP's :class:`~unified_planning.io.PDDLWriter` (which renames what PDDL
cannot spell and remembers the renaming) and comes in through jaxpne's front end and grounder, the
same path as ``jaxpne plan DOMAIN PROBLEM``. A plan comes back as IPC text parsed by UP's
:class:`~unified_planning.io.PDDLReader` with the writer's ``get_item_named``, so action and object
names map back to the problem's own :class:`~unified_planning.plans.ActionInstance` objects.
"""

from __future__ import annotations

import re
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from unified_planning.io import PDDLReader, PDDLWriter
from unified_planning.model import Problem
from unified_planning.plans import SequentialPlan

from jaxpne.pddl.grounding import load_task
from jaxpne.core.plans import format_ipc
from jaxpne.core.task import Task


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

    Raises :class:`jaxpne.core.errors.PlanningInputError` for a construct jaxpne does not ground (which
    the engine reports as an unsupported problem) and :class:`jaxpne.core.errors.UnsolvableError` when a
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


def read_pddl(domain_file: str | Path, problem_file: str | Path) -> Problem:
    """UP's :class:`PDDLReader` on two files, with one work-around applied to the domain text first.

    unified-planning 1.3's reader takes a predicate declared with a repeated parameter name, such as
    IPC logistics' ``(in ?obj ?obj)``, for a predicate of fewer arguments, and then fails on every
    use of it ("fluent: in has arity 1 but 2 parameters were passed"). Parameter names of a
    declaration mean nothing, so repeated ones are renamed (``?obj ?obj-2``) before UP reads it.
    """
    domain = Path(domain_file).read_text()
    problem = Path(problem_file).read_text()
    return PDDLReader().parse_problem_string(unique_predicate_parameters(domain), problem)


def unique_predicate_parameters(domain_text: str) -> str:
    """Rename repeated ``?names`` inside each declaration of the ``(:predicates ...)`` block."""
    start = re.search(r"\(\s*:predicates\b", domain_text, flags=re.IGNORECASE)
    if start is None:
        return domain_text
    depth, end = 0, len(domain_text)
    for i in range(start.start(), len(domain_text)):
        depth += {"(": 1, ")": -1}.get(domain_text[i], 0)
        if depth == 0:
            end = i
            break
    block = domain_text[start.end():end]

    def rename(decl: re.Match) -> str:
        seen: dict[str, int] = {}

        def one(var: re.Match) -> str:
            name = var.group().lower()
            seen[name] = seen.get(name, 0) + 1
            return var.group() if seen[name] == 1 else f"{var.group()}-{seen[name]}"

        return re.sub(r"\?[\w-]+", one, decl.group())

    block = re.sub(r"\([^()]*\)", rename, block)
    return domain_text[:start.end()] + block + domain_text[end:]
