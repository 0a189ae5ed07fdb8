"""The coverage gate's machinery (jaxpne/apps/sweep/coverage.py) in the default suite: the sample file is
checked, and an item is planned by the command line with the node limit it is given."""

import pytest

from jaxpne.core.errors import PlanningInputError
from jaxpne.apps.sweep.coverage import Item, load_sample, plan_item


def write(tmp_path, text):
    path = tmp_path / "sample.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text,message", [
    ("max_nodes = 0\n", "max_nodes must be a positive integer"),
    ("max_nodes = 10\nsize = 3\n", "unknown key"),
    ("max_nodes = 10\n[readings]\nsideways = [8]\n", "unknown reading"),
    ("max_nodes = 10\n[readings]\nfree = [0]\n", "bearing counts >= 1"),
    ('max_nodes = 10\n[sets.a]\nfolder = "x"\nproblems = ["p.pddl"]\n', "domain-folder/problem.pddl"),
    ('max_nodes = 10\n[sets.a]\nfolder = "x"\nproblems = ["d/p.pddl"]\n[sets.a.not_grounded]\nd = "why"\n',
     "both sampled and not grounded"),
    ('max_nodes = 10\n[sets.a]\nfolder = "x"\nproblems = ["d/p.pddl", "d/p.pddl"]\n', "named twice"),
])
def test_a_bad_sample_file_is_refused_with_its_name(tmp_path, text, message):
    with pytest.raises(PlanningInputError, match=message):
        load_sample(write(tmp_path, text))


def test_the_sample_names_items_and_left_out_domains(tmp_path):
    sample = load_sample(write(tmp_path, 'max_nodes = 10\n[sets.ipc]\nfolder = "benchmarks"\n'
                                         'problems = ["gripper/prob01.pddl"]\n[sets.ipc.not_grounded]\n'
                                         'snake = "negative goal"\n[readings]\nfree = [8, 16]\n'))
    assert [i.key for i in sample.items] == ["ipc/gripper/prob01", "reading/free/b08", "reading/free/b16"]
    assert sample.folders == ("benchmarks",) and sample.not_grounded == {("benchmarks", "snake"): "negative goal"}


def test_an_item_is_planned_with_its_node_limit(tmp_path):
    item = Item("reading/free/b01", reading="free", bearings=1)
    solved = plan_item(item, tmp_path, tmp_path / "a", max_nodes=30_000)
    assert solved["solved"] and solved["L"] >= 12 and 0 < solved["D"] <= 30_000 and solved["reason"] == "goal"
    cut = plan_item(item, tmp_path, tmp_path / "b", max_nodes=5)
    # the limit is checked per expansion, so the tree may end a few children past it
    assert not cut["solved"] and cut["L"] is None and cut["D"] < 100 and cut["reason"] == "node_limit"
