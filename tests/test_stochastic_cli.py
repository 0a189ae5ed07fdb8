"""``jaxpne tree`` (drawing), ``jaxpne execute`` (closed loop) and the failure options of the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from jaxpne.cli import main
from jaxpne.planning.execute import World, execute_run, predicted_states, summarize
from jaxpne.search import SearchConfig, outcomes, reference
from jaxpne.apps.eval.tree_plot import draw_tree, tree_graph
from helpers import FIG3_PLAN_NODES, FIG3_SUBGOAL_NODES, fig3_task


def fig3_graph():
    task = fig3_task()
    result, tree = reference.search(task, SearchConfig(beta=3), return_tree=True)
    return tree_graph(tree.parent, tree.action, tree.level, tree.reward, result.plan_nodes, task.action_names)


def test_tree_graph_of_fig3():
    graph = fig3_graph()
    assert graph.number_of_nodes() == 25 and graph.number_of_edges() == 24
    assert sorted(i for i in graph.nodes if graph.nodes[i]["on_plan"]) == FIG3_PLAN_NODES
    assert sorted(i for i in graph.nodes if graph.nodes[i]["subgoal"]) == FIG3_SUBGOAL_NODES
    plan_edges = sorted(e for e in graph.edges if graph.edges[e]["on_plan"])
    assert plan_edges == sorted(zip(FIG3_PLAN_NODES[:-1], FIG3_PLAN_NODES[1:]))
    assert graph.edges[20, 24]["action"] == "(discard-a)"
    assert graph.nodes[24]["level"] == 6


def test_draw_tree_png_and_svg(tmp_path):
    graph = fig3_graph()
    png = draw_tree(graph, tmp_path / "t.png", "fig3")
    svg = draw_tree(graph, tmp_path / "t.svg", "fig3")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = svg.read_text()
    assert text.lstrip().startswith("<?xml") and "<svg" in text
    # the 8 plan edges are drawn in red, the other 16 in grey (one path element each)
    assert text.count("stroke: #ff0000") >= 8


def test_cli_tree_writes_the_files(tmp_path, capsys):
    out = tmp_path / "tree.svg"
    assert main(["tree", "--bearings", "1", "--max-nodes", "60", "--svg", str(out)]) == 0
    assert out.exists() and "wrote" in capsys.readouterr().out


@pytest.mark.parametrize("argv, text", [
    (["tree", "--bearings", "1"], "--svg FILE or --png FILE"),
    (["tree", "--bearings", "1", "--png", "/nonexistent-folder/x.png"], "does not exist"),
])
def test_cli_tree_errors_exit_2(argv, text, capsys):
    assert main(argv) == 2
    assert text in capsys.readouterr().err


@pytest.mark.parametrize("value", ["nan", "1", "-0.1", "x", "inf"])
def test_cli_shutter_failure_refused(value, capsys):
    assert main(["plan", "--bearings", "1", "--shutter-failure", value]) == 2
    assert "--shutter-failure" in capsys.readouterr().err


def test_cli_failure_model_file_error_exit_2(tmp_path, capsys):
    model = tmp_path / "m.toml"
    model.write_text("[failure]\nteleport = 0.2\n")
    assert main(["plan", "--bearings", "1", "--failure-model", str(model), "--engine", "reference"]) == 2
    err = capsys.readouterr().err
    assert str(model) in err and "failure.teleport" in err


def test_cli_execute_json(capsys):
    argv = ["execute", "--bearings", "1", "--shutter-failure", "0.3", "--runs", "4", "--engine", "reference",
            "--json"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    for policy in ("reuse", "scratch"):
        s = report["policies"][policy]
        assert s["runs"] == 4 and s["success_rate"] == 1.0


def test_world_has_its_own_stream_and_fails_at_the_rate():
    task = fig3_task()
    model = (("present1", 0.3),)
    world = World(task, model, seed=5)
    state = task.init
    fails = [world.act(state, 4)[1] for _ in range(4000)]
    assert abs(np.mean(fails) - 0.3) < 0.03
    assert not any(World(task, model, seed=5).act(state, 0)[1] for _ in range(50))  # place-a never fails
    again = World(task, model, seed=5)
    assert [again.act(state, 4)[1] for _ in range(4000)] == fails  # seeded: reproducible


def test_predicted_states_keep_the_state_at_failed_tree_steps():
    task = fig3_task()
    config = SearchConfig(beta=3, seed=0, failure=(("present1", 0.9), ("present2", 0.9)))
    result = reference.search(task, config)
    failed = outcomes.failed_steps(task, config, result.plan_nodes, result.plan)
    path = predicted_states(task, task.init, result)
    assert failed
    for k in range(len(result.plan)):
        assert np.array_equal(path[k + 1], path[k]) == (k in failed or
                                                        np.array_equal(task.successor(path[k], result.plan[k]),
                                                                       path[k]))


@pytest.mark.parametrize("policy", ["reuse", pytest.param("scratch", marks=pytest.mark.slow)])
def test_execute_run_succeeds_and_counts(policy):
    task = fig3_task()
    model = (("present1", 0.5), ("present2", 0.5), ("present3", 0.5))
    records = [execute_run(task, None, SearchConfig(beta=3, failure=model), model, policy, run, 7,
                           engine="reference") for run in range(12)]
    s = summarize(records)
    assert s["success_rate"] == 1.0
    assert all(r.actions == r.first_plan_length + r.extra_actions for r in records)
    assert sum(r.world_failures for r in records) > 0
    if policy == "scratch":
        assert s["mean_replans"] > 0 and s["mean_resumed"] == 0
    else:
        assert s["mean_resumed"] > 0


def test_execute_run_that_cannot_succeed_says_why():
    task = fig3_task()
    model = (("present1", 0.5),)
    short = execute_run(task, None, SearchConfig(beta=3, failure=model), model, "reuse", 0, 7,
                        engine="reference", max_steps=3)
    assert not short.success and "step limit of 3" in short.reason
    tiny = execute_run(task, None, SearchConfig(beta=3, max_nodes=3, failure=model), model, "scratch", 0, 7,
                       engine="reference")
    assert not tiny.success and "no plan from the observed state within 3 nodes" in tiny.reason
