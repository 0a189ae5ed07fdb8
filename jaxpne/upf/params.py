"""The engine's ``params`` (``OneshotPlanner(name="jaxpne", params={...})``), checked one by one.

UP passes ``params`` as keyword arguments to the engine; values may also come as strings (from a
configuration file), so each is converted and checked here, and a bad one raises UP's own
:class:`~unified_planning.exceptions.UPValueError` naming the parameter and what is wrong.

=================  ========  ==============================================================
name               default   meaning
=================  ========  ==============================================================
``mode``           "dual"    preset, as ``jaxpne plan --mode``: ``"dual"`` (the command line's default),
                             ``"robust"`` or ``"paper"`` (the paper's PNE; the defaults below are its)
``beta``           5         bridging factor (0 = plain UCT; "dual", "robust": 0)
``c``              sqrt 2    UCT exploration constant
``kappa``          3         exponent of the action-repetition term
``max_nodes``      30000     node limit ("dual", "robust": 10^6)
``seed``           None      random tie-break seed (None = lowest node index, deterministic)
``engine``         "auto"    ``"auto"``, ``"jax"`` or ``"reference"`` (all build the same tree;
                             auto, as on the CLI: the reference for small trees, then JAX)
``shorten``        False     post-process the plan (:mod:`jaxpne.shorten`; "dual", "robust": True)
``prune_repeated``  False    skip children whose state repeats an ancestor's
``sigma_per_schema`` False   count repetitions per action schema
``anytime``        False     (OneshotPlanner) search on to the node limit, keep the shortest plan
``action_reduction`` True    AR by IK when the task is the bearing cell's (as on the CLI)
=================  ========  ==============================================================

A parameter given explicitly overrides the preset's value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from unified_planning.exceptions import UPValueError

from jaxpne.search.config import DEFAULT_MODE  # the mode without a "mode" parameter: the command line's

# Presets: each maps to explicit parameter values (a later preset adds its own line here).
MODES: dict[str, dict[str, Any]] = {
    "paper": {"beta": 5},
    "robust": {"beta": 0, "max_nodes": 1_000_000, "shorten": True},  # novelty: SearchConfig.robust()
    "dual": {"beta": 0, "max_nodes": 1_000_000, "shorten": True},  # novelty, dual: SearchConfig.dual_preset()
}


ENGINES = ("auto", "jax", "reference")


@dataclass(frozen=True)
class EngineParams:
    mode: str = "paper"
    beta: int = 5
    c: float = math.sqrt(2.0)
    kappa: float = 3.0
    max_nodes: int = 30_000
    seed: int | None = None
    engine: str = "auto"
    shorten: bool = False
    prune_repeated: bool = False
    sigma_per_schema: bool = False
    anytime: bool = False
    action_reduction: bool = True

    def search_config(self):
        from jaxpne.search import SearchConfig

        # the mode's preset (robust: novelty) with every explicit value applied over it
        return SearchConfig.for_mode(self.mode, beta=self.beta, c=self.c, kappa=self.kappa,
                                     max_nodes=self.max_nodes, seed=self.seed,
                                     prune_repeated_states=self.prune_repeated,
                                     sigma_per_schema=self.sigma_per_schema, anytime=self.anytime,
                                     shorten=self.shorten)


def _int(name: str, value: Any, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, str)) and not (
            isinstance(value, float) and value.is_integer()):
        raise UPValueError(f"jaxpne parameter {name} must be an integer, got {value!r}")
    try:
        number = int(value)
    except ValueError:
        raise UPValueError(f"jaxpne parameter {name} must be an integer, got {value!r}") from None
    if number < low or (high is not None and number >= high):
        bound = f">= {low}" if high is None else f"in [{low}, {high})"
        raise UPValueError(f"jaxpne parameter {name} must be {bound}, got {number}")
    return number


def _float(name: str, value: Any, positive: bool) -> float:
    try:
        number = float(value) if not isinstance(value, bool) else math.nan
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number) or (positive and number <= 0) or (not positive and number < 0):
        raise UPValueError(f"jaxpne parameter {name} must be a finite number "
                           f"{'> 0' if positive else '>= 0'}, got {value!r}")
    return number


def _bool(name: str, value: Any) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.strip().lower() in ("true", "false", "1", "0", "yes", "no"):
        return value.strip().lower() in ("true", "1", "yes")
    raise UPValueError(f"jaxpne parameter {name} must be true or false, got {value!r}")


def _choice(name: str, value: Any, choices) -> str:
    if not isinstance(value, str) or value.strip().lower() not in choices:
        raise UPValueError(f"jaxpne parameter {name} must be one of {', '.join(choices)}, got {value!r}")
    return value.strip().lower()


CHECKS = {
    "mode": lambda v: _choice("mode", v, tuple(MODES)),
    "beta": lambda v: _int("beta", v, 0),
    "c": lambda v: _float("c", v, positive=False),
    "kappa": lambda v: _float("kappa", v, positive=False),
    "max_nodes": lambda v: _int("max_nodes", v, 1),
    "seed": lambda v: None if v is None or (isinstance(v, str) and v.strip().lower() == "none")
    else _int("seed", v, 0, 2**32),
    "engine": lambda v: _choice("engine", v, ENGINES),
    "shorten": lambda v: _bool("shorten", v),
    "prune_repeated": lambda v: _bool("prune_repeated", v),
    "sigma_per_schema": lambda v: _bool("sigma_per_schema", v),
    "anytime": lambda v: _bool("anytime", v),
    "action_reduction": lambda v: _bool("action_reduction", v),
}


def parse_params(params: dict[str, Any]) -> EngineParams:
    """Checked :class:`EngineParams` from UP's ``params`` (preset first, explicit values over it)."""
    unknown = sorted(set(params) - set(CHECKS))
    if unknown:
        raise UPValueError(f"unknown jaxpne parameter(s) {', '.join(unknown)}; known: {', '.join(CHECKS)}")
    mode = CHECKS["mode"](params.get("mode", DEFAULT_MODE))
    values = {**MODES[mode], **params, "mode": mode}
    return EngineParams(**{k: CHECKS[k](v) for k, v in values.items()})
