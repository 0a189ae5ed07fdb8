"""The engine's ``params`` (``OneshotPlanner(name="jaxpne", params={...})``), checked one by one.

UP passes ``params`` as keyword arguments to the engine; values may also come as strings (from a
configuration file), so each is converted and checked here, and a bad one raises UP's own
:class:`~unified_planning.exceptions.UPValueError` naming the parameter and what is wrong.

=================  ========  ==============================================================
name               default   meaning
=================  ========  ==============================================================
``mode``           "dual"    preset (:mod:`jaxpne.search.presets`), as ``jaxpne plan --mode``: ``"dual"``
                             (the command line's default), ``"robust"``, ``"paper"`` (the paper's PNE)
                             or ``"uct"``; the values below default to the preset's
``beta``           5         bridging factor (0 = plain UCT; "dual", "robust": 0)
``c``              sqrt 2    UCT exploration constant
``kappa``          3         exponent of the action-repetition term
``max_nodes``      30000     node limit ("dual", "robust": 10^6)
``seed``           None      random tie-break seed (None = lowest node index, deterministic)
``engine``         "auto"    ``"auto"``, ``"jax"``, ``"numpy"`` or ``"reference"`` (all build the same
                             tree; auto, as on the CLI: the NumPy engine for small trees, then JAX)
``shorten``        mode's    post-process the plan (:mod:`jaxpne.planning.shorten`; on in robust)
``prune_repeated_states`` False  skip children whose state repeats an ancestor's (alias: ``prune_repeated``)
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

from jaxpne.search.presets import DEFAULT_ENGINE, DEFAULT_MODE, ENGINES, MODES, SHORTEN_BY_DEFAULT, USER_SETTINGS

# The names UP users may have written before the settings took the config's field names.
ALIASES = {"prune_repeated": "prune_repeated_states"}


@dataclass(frozen=True)
class EngineParams:
    """Checked params: a mode (a preset of :mod:`jaxpne.search.presets`) and the values given over it."""

    mode: str = DEFAULT_MODE
    settings: tuple[tuple[str, Any], ...] = ()  # explicit search settings (presets.USER_SETTINGS)
    engine: str = DEFAULT_ENGINE
    shorten: bool | None = None  # None: the mode's default (presets.SHORTEN_BY_DEFAULT)
    action_reduction: bool = True

    def search_config(self):
        from jaxpne.search import SearchConfig

        return SearchConfig.for_mode(self.mode, **dict(self.settings))

    @property
    def shortens(self) -> bool:
        return SHORTEN_BY_DEFAULT[self.mode] if self.shorten is None else self.shorten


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
    "mode": lambda v: _choice("mode", v, MODES),
    "beta": lambda v: _int("beta", v, 0),
    "c": lambda v: _float("c", v, positive=False),
    "kappa": lambda v: _float("kappa", v, positive=False),
    "max_nodes": lambda v: _int("max_nodes", v, 1),
    "seed": lambda v: None if v is None or (isinstance(v, str) and v.strip().lower() == "none")
    else _int("seed", v, 0, 2**32),
    "engine": lambda v: _choice("engine", v, ENGINES),
    "shorten": lambda v: _bool("shorten", v),
    "prune_repeated_states": lambda v: _bool("prune_repeated_states", v),
    "sigma_per_schema": lambda v: _bool("sigma_per_schema", v),
    "anytime": lambda v: _bool("anytime", v),
    "action_reduction": lambda v: _bool("action_reduction", v),
}
assert set(USER_SETTINGS) <= set(CHECKS), "every user setting of the presets has its check here"


def parse_params(params: dict[str, Any]) -> EngineParams:
    """Checked :class:`EngineParams` from UP's ``params`` (the mode's preset, explicit values over it)."""
    params = {ALIASES.get(k, k): v for k, v in params.items()}
    unknown = sorted(set(params) - set(CHECKS))
    if unknown:
        raise UPValueError(f"unknown jaxpne parameter(s) {', '.join(unknown)}; known: {', '.join(CHECKS)}")
    values = {k: CHECKS[k](v) for k, v in params.items()}
    settings = tuple((k, values[k]) for k in USER_SETTINGS if k in values)
    return EngineParams(mode=values.get("mode", DEFAULT_MODE), settings=settings,
                        engine=values.get("engine", DEFAULT_ENGINE), shorten=values.get("shorten"),
                        action_reduction=values.get("action_reduction", True))
