"""Arms from example-robot-data (the optional extra ``robots``): each loads from its URDF in the
installed wheel and reports its reachability map over a one-table scene; the Panda's batched IK has
no false negatives on 2000 targets reachable by construction. Run with ``-m robots``."""

import math
from pathlib import Path

import numpy as np
import pytest

from kinematics.cell.scene import load_scene
from kinematics.ik.batched_ik import BatchedIK, SolverSettings, beyond_reach
from kinematics.ik.reachability import reachability_map
from kinematics.model import transforms as tf
from kinematics.model.urdf_loader import example_robot_data_root, load_urdf, urdf_path

pytestmark = pytest.mark.robots

# (example-robot-data path, base link, tool link, joints)
ARMS = {
    "panda": ("panda_description/urdf/panda.urdf", "panda_link0", "panda_hand_tcp", 7),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "base_link", "tool0", 6),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_link_base", "j2s6s200_end_effector", 6),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_base", "link_eef", 7),
}

# the one-table scene, a template shared with scripts/bench_cell_ik.py
ONE_TABLE = (Path(__file__).parent / "data" / "one-table-scene.toml.in").read_text()


def test_extra_is_installed_where_the_loader_looks():
    root = example_robot_data_root()
    assert (root / ARMS["panda"][0]).is_file()


@pytest.mark.parametrize("arm", sorted(ARMS))
def test_arm_loads_and_reports_its_reachability_map(tmp_path, arm):
    path, base, tool, dof = ARMS[arm]
    scene_file = tmp_path / "cell.toml"
    scene_file.write_text(ONE_TABLE.format(arm=arm, path=path, base=base, tool=tool))
    scene = load_scene(scene_file)
    model = scene.robots["r1"].model
    assert model.dof == dof and np.all(model.lower < model.upper)
    # meshes resolved inside the wheel (package://example-robot-data/... URIs)
    meshes = [g.path for geoms in model.collisions.values() for g in geoms if g.shape == "mesh"]
    assert all(p.startswith(str(example_robot_data_root().parents[1])) for p in meshes)
    reach = reachability_map(scene, "r1", use_cache=False)
    print(reach.format())
    assert reach.num_spots == 19
    table = reach.table
    # every positive is re-checked here independently: float64 FK of its q within tolerance and limits
    ok = np.flatnonzero(table.feasible)
    q = table.q[ok, :dof]
    pos, rot = tf.pose_errors(model.forward_kinematics(q), table.targets[ok])
    assert (pos < 1e-3).all() and (rot < 1e-2).all() and model.within_limits(q).all()
    # the map is not trivial: a near spot is reached, the spots beyond the URDF's reach bound are not
    top = reach.reach[("t1", "top")] | reach.reach[("t1", "side")]
    assert top[:4].any()
    far = beyond_reach(table.targets, 1e-3, model)
    assert far.any() and not table.feasible[far].any()


def test_panda_no_false_negatives_on_2000_reachable_targets():
    """Targets = FK of 2000 configurations drawn uniformly inside the Panda's URDF limits (reachable
    by construction): the batched IK finds every one (docs/kinematics.md, "Any arm")."""
    path, base, tool, _ = ARMS["panda"]
    model = load_urdf(urdf_path(f"example-robot-data:{path}"), base, tool)
    rng = np.random.default_rng(7)
    q = rng.uniform(model.lower, model.upper, size=(2000, model.dof))
    targets = model.forward_kinematics(q)
    result = BatchedIK(SolverSettings(), model).solve(targets)
    missed = np.flatnonzero(~result.feasible)
    assert missed.size == 0, f"{missed.size} false negatives, e.g. q = {q[missed[:3]].round(3).tolist()}"
    assert model.within_limits(result.q).all()
    pos, rot = tf.pose_errors(model.forward_kinematics(result.q), targets)
    assert pos.max() < 1e-3 and rot.max() < 1e-2
    assert math.isfinite(float(pos.max()))
