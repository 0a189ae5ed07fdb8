"""Every IPC problem of ../shared/benchmarks that ``jaxpne plan`` solves is solved through
``OneshotPlanner(name="jaxpne")`` too, with a plan UP's validator accepts (marker ``ipc``)."""

from __future__ import annotations

import pytest
import unified_planning as up
from unified_planning.engines import PlanGenerationResultStatus as Status
from unified_planning.shortcuts import OneshotPlanner, PlanValidator, get_environment

import jaxpne.apps.upf  # noqa: F401 - registers the engine
from conftest import IPC_COUNT, ipc_params, ipc_problems
from jaxpne.pddl.grounding import load_task
from jaxpne.planning.planner import plan_task
from jaxpne.search import SearchConfig
from jaxpne.apps.upf.convert import read_pddl

pytestmark = pytest.mark.ipc
PROBLEMS = ipc_problems()
get_environment().credits_stream = None


# UP params -> the same run of `jaxpne plan`: the paper's mode (beta 5, D_max 3 * 10^4: every problem
# within seconds, so all 30 run twice in this step), and `--mode paper --prune-repeated --shorten`.
# The default mode through UP is checked in tests/test_upf.py.
SETTINGS = {
    "paper": ({"mode": "paper"}, dict(config=SearchConfig(beta=5), engine="auto")),
    "prune-shorten": ({"mode": "paper", "prune_repeated": True, "shorten": True},
                      dict(config=SearchConfig(beta=5, prune_repeated_states=True), engine="auto", shorten=True)),
}


@pytest.mark.parametrize("setting", SETTINGS)
@pytest.mark.parametrize("domain,problem", ipc_params(PROBLEMS))
def test_up_engine_solves_what_the_cli_solves(ipc_dir, domain, problem, setting):
    assert len(PROBLEMS) == IPC_COUNT, f"expected {IPC_COUNT} problems under {ipc_dir}"
    params, cli_args = SETTINGS[setting]
    cli = plan_task(load_task(domain, problem), **cli_args)
    up_problem = read_pddl(domain, problem)
    with OneshotPlanner(name="jaxpne", params=params) as planner:
        result = planner.solve(up_problem)
    print(f"{setting} {domain.parent.name}/{problem.name}: cli solved={cli.result.solved} L={len(cli.plan)} "
          f"up {result.status.name} L={result.metrics.get('L')} L_search={result.metrics.get('L_search')}")
    if not cli.result.solved:
        assert result.status == Status.UNSOLVABLE_INCOMPLETELY and cli.result.reason == "node_limit"
        return
    assert result.status == Status.SOLVED_SATISFICING, [m.message for m in result.log_messages or []]
    with PlanValidator(name="sequential_plan_validator") as validator:
        check = validator.validate(up_problem, result.plan)
    assert check.status == up.engines.ValidationResultStatus.VALID, str(check)
    # UP's PDDL round trip grounds the same task, so the search is the same one
    steps = [f"({ai.action.name} {' '.join(str(p) for p in ai.actual_parameters)})".replace(" )", ")")
             for ai in result.plan.actions]
    assert steps == cli.plan_names
