"""Write a ground task (optionally reduced by AR) as grounded PDDL that any STRIPS planner reads.

One parameterless action per kept ground action, one nullary predicate per atom. Action ``i`` is
named ``a{i}-{schema}-{args}`` so a peer's plan maps back to our action indices by the prefix alone,
whatever the peer does to case or punctuation.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from jaxpne.core import bits
from jaxpne.core.task import Task
from jaxpne.core.inputs import write_output_text


def _symbol(name: str) -> str:
    """``"(on be1 t1-s1)"`` -> ``"on-be1-t1-s1"``: a PDDL name (letters, digits, ``-``, ``_``)."""
    inner = name.strip("()").replace(" ", "-")
    return re.sub(r"[^a-z0-9_-]", "_", inner.lower())


def atom_symbols(task: Task) -> list[str]:
    return [f"f{i}-{_symbol(a)}" for i, a in enumerate(task.atoms)]


def action_symbol(task: Task, a: int) -> str:
    return f"a{a}-{_symbol(task.action_names[a])}"


def grounded_pddl(task: Task, keep: np.ndarray | None = None) -> tuple[str, str]:
    """(domain text, problem text) of ``task`` restricted to the actions flagged in ``keep`` (``bool[A]``)."""
    keep = np.ones(task.num_actions, bool) if keep is None else np.asarray(keep, bool)
    facts = atom_symbols(task)

    def conj(indices, negate=False):
        parts = [f"({facts[i]})" for i in indices]
        if negate:
            parts = [f"(not {p})" for p in parts]
        return parts

    any_negative = bool(task.pre_neg[keep].any())
    lines = [f"(define (domain {_symbol(task.name)}-grounded)",
             "  (:requirements :strips" + (" :negative-preconditions" if any_negative else "") + ")",
             "  (:predicates " + " ".join(f"({f})" for f in facts) + ")"]
    for a in np.flatnonzero(keep):
        pre = conj(bits.unpack(task.pre_pos[a])) + conj(bits.unpack(task.pre_neg[a]), negate=True)
        eff = conj(bits.unpack(task.add[a])) + conj(bits.unpack(task.delete[a]), negate=True)
        lines += [f"  (:action {action_symbol(task, int(a))}",
                  "    :parameters ()",
                  f"    :precondition (and {' '.join(pre)})",
                  f"    :effect (and {' '.join(eff)}))"]
    lines.append(")")
    problem = [f"(define (problem {_symbol(task.name)}-grounded)",
               f"  (:domain {_symbol(task.name)}-grounded)",
               "  (:init " + " ".join(conj(bits.unpack(task.init))) + ")",
               "  (:goal (and " + " ".join(conj(bits.unpack(task.goal))) + ")))"]
    return "\n".join(lines) + "\n", "\n".join(problem) + "\n"


def write_grounded_pddl(task: Task, out_dir: str | Path, keep: np.ndarray | None = None) -> tuple[Path, Path]:
    from jaxpne.core.inputs import OutputFiles

    out = Path(out_dir)
    domain_text, problem_text = grounded_pddl(task, keep)
    domain, problem = out / "domain.pddl", out / "problem.pddl"
    with OutputFiles() as files:
        files.write_text(domain, domain_text, "--out")
        files.write_text(problem, problem_text, "--out")
    return domain, problem


def plan_from_symbols(steps: list[str]) -> list[int]:
    """Peer plan steps (``(a17-pick-top-r1-be1-t1-s1)``, any case) -> our action indices."""
    out = []
    for step in steps:
        m = re.match(r"\(?\s*a(\d+)-", step.strip().lower())
        if not m:
            raise ValueError(f"plan step {step!r} is not an exported grounded action")
        out.append(int(m.group(1)))
    return out
