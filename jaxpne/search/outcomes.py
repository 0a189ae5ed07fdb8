"""Stochastic outcomes of ``simulateAction`` (paper Sec. III-D): actions that fail and change nothing.

The paper's example is an inspection camera that fails to trigger its shutter with probability ``f``
when a bearing is presented. A *failure model* gives some action schemas a failure probability
``0 <= f < 1``; a failed action leaves the state unchanged (the child is still created, its state is
its parent's, its reward 0).

Outcomes are drawn by a counter-based generator, not by a stream: the outcome of action ``a``
expanded at node ``i`` is ``outcome_bits(seed word, i, a) < threshold[a]``, an integer hash that
NumPy and jax.numpy evaluate to the same bits. Both engines number nodes alike, so they draw the
same outcome for the same node and still agree node for node. The seed word is the tie-break's
(:func:`common.seed_word`), hashed with a different salt, so the outcome bits are independent of the
tie-break priorities; ``seed=None`` draws from the word 0 (deterministic too).

A model is a tuple of ``(schema, f)`` pairs (hashable, so it can sit in the frozen
:class:`~jaxpne.search.config.SearchConfig`); the empty tuple is the deterministic task.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from jaxpne.core.errors import PlanningInputError
from jaxpne.core.inputs import read_input_text
from jaxpne.core.task import Task
from jaxpne.core.validate import ValidationResult, validate_plan

FailureModel = tuple[tuple[str, float], ...]  # ((schema, f), ...), sorted by schema
OUTCOME_SALT = 0x5BD1E995  # differs from the tie-break's golden-ratio constant
SHUTTER_PREFIX = "present"  # --shutter-failure: every schema whose name starts with this


def _checked_probability(value, where: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PlanningInputError(f"{key}: the failure probability must be a number, got {value!r}", where)
    f = float(value)
    if math.isnan(f) or not 0.0 <= f < 1.0:
        raise PlanningInputError(f"{key}: the failure probability must be in [0, 1), got {value!r}", where)
    return f


def shutter_failure(task: Task, f: float, where: str = "--shutter-failure") -> FailureModel:
    """The paper's model: every ``present-*`` schema of ``task`` fails with probability ``f``."""
    f = _checked_probability(f, where, "f")
    schemas = [s for s in task.schema_names if s.startswith(SHUTTER_PREFIX)]
    if not schemas:
        raise PlanningInputError(f"the task has no {SHUTTER_PREFIX}-* action schema to fail", where)
    return tuple(sorted((s, f) for s in schemas)) if f > 0 else ()


def load_failure_model(path: str | Path, task: Task) -> FailureModel:
    """A model file (TOML): ``[failure]`` with ``schema = f`` entries, e.g. ``present-top = 0.3``.

    Unknown schemas, values outside ``[0, 1)``, NaN, other sections and bad bytes raise
    :class:`PlanningInputError` naming the file and the key.
    """
    text, where = read_input_text(path, "the failure model")  # folders, devices, bad bytes: exit 2
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise PlanningInputError(f"not a TOML file: {err}", where) from None
    extra = sorted(set(data) - {"failure"})
    if extra:
        raise PlanningInputError(f"unknown section or key {extra[0]!r} (the file holds one [failure] table)",
                                 where)
    table = data.get("failure")
    if not isinstance(table, dict) or not table:
        raise PlanningInputError("the file needs a non-empty [failure] table of schema = probability", where)
    known = set(task.schema_names)
    model = []
    for schema, value in table.items():
        if schema not in known:
            raise PlanningInputError(f"failure.{schema}: the task has no action schema {schema!r} "
                                     f"(schemas: {', '.join(sorted(known))})", where)
        f = _checked_probability(value, where, f"failure.{schema}")
        if f > 0:
            model.append((schema, f))
    return tuple(sorted(model))


def failure_thresholds(task: Task, model: FailureModel) -> np.ndarray:
    """``uint32[A]``: an action fails iff its outcome bits are below its threshold (0 = never fails)."""
    by_schema = dict(model)
    probs = np.array([by_schema.get(s, 0.0) for s in task.action_schemas], dtype=np.float64)
    return np.minimum(np.round(probs * 2.0**32), 2.0**32 - 1).astype(np.uint32)


def outcome_bits(seed_mix, node, actions, xp=np):
    """``uint32``: the outcome bits of ``actions`` expanded at ``node`` under seed word ``seed_mix``.

    Kept identical in both engines (NumPy ``xp=np`` and jax.numpy ``xp=jnp`` give the same bits):
    lowbias32 of the node's key, then once more with the action mixed in.
    """
    u32 = xp.uint32
    with np.errstate(over="ignore"):
        x = xp.asarray(node).astype(u32) * u32(0x9E3779B9) ^ (xp.asarray(seed_mix, dtype=u32) ^ u32(OUTCOME_SALT))
        x = _mix(x, xp)
        x = _mix(x ^ (xp.asarray(actions).astype(u32) * u32(0x85EBCA6B)), xp)
    return x


def _mix(x, xp):
    u32 = xp.uint32
    x = x ^ (x >> u32(16))
    x = x * u32(0x7FEB352D)
    x = x ^ (x >> u32(15))
    x = x * u32(0x846CA68B)
    return x ^ (x >> u32(16))


def failed(thresholds, seed_mix, node, actions, xp=np):
    """``bool[k]``: which of ``actions`` (expanded at ``node``) fail."""
    return outcome_bits(seed_mix, node, actions, xp) < thresholds[actions]


def apply_failures(children, state, thresholds, seed_mix, node, actions, xp=np):
    """``children uint32[k, W]`` with the rows of failed actions replaced by ``state`` (unchanged).

    The one call each engine makes: ``reference.simulate_action`` and ``expansion.expand`` (over all
    ``A`` actions there, ``actions = arange(A)``).
    """
    fails = failed(thresholds, seed_mix, node, actions, xp)
    return xp.where(fails[:, None], state[None, :], children)


def failed_steps(task: Task, config, plan_nodes: list[int], plan: list[int]) -> list[int]:
    """0-based steps of ``plan`` whose action failed in the tree (``plan_nodes``: root .. goal node)."""
    if not config.failure or not plan:
        return []
    from jaxpne.search import common

    thresholds = failure_thresholds(task, config.failure)
    seed_mix = common.seed_word(config.seed)
    parents = np.asarray(plan_nodes[:-1], dtype=np.int64)
    fails = [bool(failed(thresholds, seed_mix, np.array([p]), np.array([a]))[0]) for p, a in zip(parents, plan)]
    return [k for k, f in enumerate(fails) if f]


def validate_with_outcomes(task: Task, plan: list[int], failed: list[int],
                           feasible_actions: np.ndarray | None = None) -> ValidationResult:
    """Replay ``plan`` where the steps in ``failed`` change nothing: each must be applicable where it
    is taken, and the steps that succeed must form a valid plan."""
    failed_set = set(failed)
    succeeded = [a for k, a in enumerate(plan) if k not in failed_set]
    state = task.init.copy()
    for k, a in enumerate(plan):
        if k in failed_set:
            if not task.applicable_mask(state)[a]:
                return ValidationResult(False, f"step {k + 1}: {task.action_names[a]} (failed) is not "
                                        "applicable", k + 1)
        else:
            state = task.successor(state, a)
    return validate_plan(task, succeeded, feasible_actions)
