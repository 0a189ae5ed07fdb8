"""Planned trajectories in the playback: the arms pass through every planned waypoint, in its phase window."""

import json
from pathlib import Path

import numpy as np
import pytest

from jaxpne.apps.cmd.motion_cmd import FORMAT, load_trajectory
from jaxpne.apps.playback.keyframes import AT_TARGET, BACK_AT_APPROACH, EFFECT, LEAVE_TARGET, TO_APPROACH
from jaxpne.apps.playback.plan_input import load_plan
from jaxpne.apps.playback.planned import with_planned_tracks
from jaxpne.apps.playback.replay import prepare

PLAN = Path(__file__).parent / "data" / "plan-b1-found.json"


@pytest.fixture(scope="module")
def playback():
    plan = load_plan(PLAN)
    return prepare(plan.names, plan.num_bearings)


def fabricated(tl, detour=0.4):
    """A trajectory in the file format from the timeline's own keyframes, with a detour waypoint in
    every transit (the planner's output shape, built without it)."""
    steps, current = [], {r: tl.q_at(r, 0.0) for r in tl.robots}
    for step in tl.steps:
        span = step.end - step.start
        robots = list(step.robots)
        app = {r: tl.q_at(r, step.start + TO_APPROACH * span) for r in robots}
        grasp = {r: tl.q_at(r, step.start + AT_TARGET * span) for r in robots}
        wp, phases, times = [np.concatenate([current[r] for r in robots])], [], [0.0]
        for r in robots:
            mid = dict(current)
            mid[r] = (current[r] + app[r]) / 2 + detour
            for q in (mid[r], app[r]):
                current[r] = q
                wp.append(np.concatenate([current[x] for x in robots]))
                phases.append(f"transit:{r}")
                times.append(times[-1] + 1.0)
        for phase, q in (("approach", grasp), ("dwell", grasp), ("retreat", app)):
            wp.append(np.concatenate([q[r] for r in robots]))
            phases.append(phase)
            times.append(times[-1] + 0.5)
        for r in robots:
            current[r] = app[r]
        steps.append({"step": step.index + 1, "action": step.name, "robots": robots, "waypoints": np.stack(wp).tolist(),
                      "times": times, "phases": phases, "effect_time": 0.0})
    return {"format": FORMAT, "steps": steps}


def test_arms_follow_the_planned_waypoints(playback):
    tl = playback.timeline
    traj = fabricated(tl)
    planned = with_planned_tracks(tl, traj)
    assert planned.duration == tl.duration and planned.steps == tl.steps
    for step, s in zip(tl.steps, traj["steps"]):
        q = np.asarray(s["waypoints"])
        span = step.end - step.start
        dwell = s["phases"].index("dwell")
        before = np.diff(s["times"])[:dwell]  # these share 0 .. AT_TARGET of the step by planned time
        ends = {k: AT_TARGET * np.cumsum(before)[k] / before.sum() for k in range(dwell)}
        ends[dwell] = LEAVE_TARGET
        ends[dwell + 1] = BACK_AT_APPROACH  # one retreat segment
        for k, frac in ends.items():
            for i, r in enumerate(s["robots"]):
                np.testing.assert_allclose(planned.q_at(r, step.start + frac * span), q[k + 1, 6 * i:6 * i + 6],
                                           atol=1e-9)
        for i, r in enumerate(s["robots"]):  # the effect happens at the grasp
            np.testing.assert_allclose(planned.q_at(r, step.start + EFFECT * span), q[dwell, 6 * i:6 * i + 6], atol=1e-9)
        # the detour is shown: half way through the first transit the arm is off the timeline's line
        r = s["robots"][0]
        t_mid = step.start + ends[0] * span
        assert np.max(np.abs(planned.q_at(r, t_mid) - tl.q_at(r, t_mid))) > 0.1
    # held bearings ride with the planned grippers
    t = tl.steps[0].start + LEAVE_TARGET * (tl.steps[0].end - tl.steps[0].start) + 0.01
    b = tl.steps[0].bearing
    assert planned.holder_at(b, t) == tl.steps[0].robots[0]
    np.testing.assert_allclose(planned.bearing_pose(b, t)[:3, 3], tl.bearing_pose(b, t)[:3, 3], atol=1e-6)


def test_a_trajectory_of_another_plan_is_rejected(playback, tmp_path):
    traj = fabricated(playback.timeline)
    traj["steps"][2]["action"] = "(pick-top r2 be1 t2-s1)"
    with pytest.raises(ValueError, match="step 3"):
        with_planned_tracks(playback.timeline, traj)
    traj = fabricated(playback.timeline)
    traj["steps"][1]["waypoints"][0][0] += 0.5  # does not start where step 1 left the arm
    with pytest.raises(ValueError, match="step 2"):
        with_planned_tracks(playback.timeline, traj)
    path = tmp_path / "traj.json"
    path.write_text(json.dumps(fabricated(playback.timeline)))
    from jaxpne.core.errors import PlanningInputError

    with pytest.raises(PlanningInputError, match="steps, the plan has"):
        load_trajectory(path, num_steps=3)
