"""Planned trajectories in the playback: the arms follow ``jaxpne motion``'s collision-free paths.

:func:`with_planned_tracks` replaces the robots' joint keyframes of a :class:`Timeline` by the
waypoints of a trajectory file (:mod:`jaxpne.apps.cmd.motion_cmd`). The geometric path is the planned one
exactly (the playback eases along each straight joint-space segment between waypoints); the timing is
fitted into the playback's phase windows of each step (the segments before the dwell in 0..0.5 of the
step, in proportion to their planned times, the dwell 0.5..0.7 with the effect at 0.6, the retreats
0.7..0.9), so steps keep the playback's fixed length and the labels, held bearings and faces stay in
step. The real times are in the file (``times``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from jaxpne.apps.playback.keyframes import AT_TARGET, BACK_AT_APPROACH, LEAVE_TARGET, RobotTrack, Timeline

def _step_keys(step, planned: dict) -> dict[str, list[tuple[float, np.ndarray]]]:
    """Per moving robot: ``(time, q)`` keys of one planned step on the playback's clock.

    The segments before the dwell share 0 .. AT_TARGET of the step in proportion to their planned
    times, the dwell is AT_TARGET .. LEAVE_TARGET (the effect in it), the segments after it share
    LEAVE_TARGET .. BACK_AT_APPROACH."""
    q = np.asarray(planned["waypoints"], dtype=np.float64)
    times = np.asarray(planned["times"], dtype=np.float64)
    phases = planned["phases"]
    robots = planned["robots"]
    span = step.end - step.start
    dwell = phases.index("dwell")
    durations = np.diff(times)
    fractions = np.empty(len(phases))  # end of each segment, as a fraction of the step
    for lo, hi, seg in ((0.0, AT_TARGET, range(dwell)), (LEAVE_TARGET, BACK_AT_APPROACH, range(dwell + 1, len(phases)))):
        seg = list(seg)
        share = durations[seg] if len(seg) and durations[seg].sum() > 0 else np.ones(len(seg))
        fractions[seg] = lo + (hi - lo) * np.cumsum(share) / max(share.sum(), 1e-12)
    fractions[dwell] = LEAVE_TARGET
    keys: dict[str, list[tuple[float, np.ndarray]]] = {r: [(step.start, q[0, 6 * i:6 * i + 6])] for i, r in enumerate(robots)}
    for k in range(len(phases)):
        for i, r in enumerate(robots):
            keys[r].append((step.start + fractions[k] * span, q[k + 1, 6 * i:6 * i + 6]))
    return keys


def with_planned_tracks(timeline: Timeline, trajectory: dict) -> Timeline:
    """``timeline`` with every robot following the planned steps of ``trajectory`` (a loaded traj.json).

    Raises ``ValueError`` naming the step where the file and the plan disagree (another action, other
    robots, or a start that is not where the previous planned step left the robot).
    """
    steps = trajectory["steps"]
    if len(steps) != len(timeline.steps):
        raise ValueError(f"the trajectory has {len(steps)} steps, the plan {len(timeline.steps)}")
    keys = {r: [(0.0, track.q[0])] for r, track in timeline.robots.items()}
    for step, planned in zip(timeline.steps, steps):
        if planned["action"] != step.name or sorted(planned["robots"]) != sorted(step.robots):
            raise ValueError(f"step {step.index + 1}: the trajectory moves {planned['robots']} for "
                             f"{planned['action']}, the plan has {step.name}")
        for robot, ks in _step_keys(step, planned).items():
            if np.max(np.abs(ks[0][1] - keys[robot][-1][1])) > 1e-6:
                raise ValueError(f"step {step.index + 1}: the trajectory starts {robot} elsewhere than the "
                                 "previous step left it")
            keys[robot] += ks
    end = timeline.duration
    tracks = {}
    for robot, ks in keys.items():
        ks.append((end, ks[-1][1]))
        tracks[robot] = RobotTrack(np.array([t for t, _ in ks]), np.stack([q for _, q in ks]))
    return replace(timeline, robots=tracks)
