"""jaxpne inside the unified-planning framework (UP): an engine named ``"jaxpne"``.

    import jaxpne.apps.upf                      # registers "jaxpne" in UP's global environment
    from unified_planning.shortcuts import OneshotPlanner
    with OneshotPlanner(name="jaxpne", params={"mode": "paper", "shorten": True}) as planner:
        result = planner.solve(problem)

unified-planning 1.3 finds engines only in its built-in table, in an ``up.ini`` file, or through
``get_environment().factory.add_engine`` (it reads no package entry points), so importing this
package calls :func:`register` once for the global environment; :func:`register` adds the engine to
any other environment. Needs the ``up`` extra (``pip install 'jaxpne[up]'``).
"""

from __future__ import annotations

try:
    import unified_planning  # noqa: F401
except ImportError as e:  # pragma: no cover - depends on the install
    raise ImportError("jaxpne.apps.upf needs unified-planning: pip install 'jaxpne[up]'") from e

from jaxpne.apps.upf.engine import ENGINE_NAME, JaxpneEngine, supported_kind, unsupported_features

__all__ = ["ENGINE_NAME", "JaxpneEngine", "register", "supported_kind", "unsupported_features"]


def register(environment=None) -> None:
    """Add the ``"jaxpne"`` engine to UP's factory (the global environment by default); idempotent."""
    from unified_planning.environment import get_environment

    factory = (environment or get_environment()).factory
    if ENGINE_NAME not in factory.engines:
        factory.add_engine(ENGINE_NAME, "jaxpne.apps.upf.engine", "JaxpneEngine")


register()
