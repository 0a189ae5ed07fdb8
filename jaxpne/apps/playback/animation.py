"""Timeline -> one Meshcat animation; the self-contained HTML file.

Joints and bearings are sampled at ``fps`` and keys that merely repeat their neighbours are dropped
(a still robot costs two keys per hold), so the file grows with motion, not with idle time. Joint
groups get quaternion keys only (their origins are static); bearings get position and quaternion;
labels and face markers get boolean ``visible`` keys.

The exported page also gets a small overlay (``#jaxpne-step``) that shows the current step's name
from the animation clock (``viewer.animator.time``), in addition to the in-scene label panels.
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass

import numpy as np

from jaxpne.problems.bearing import FACES
from jaxpne.apps.playback import scene_graph as sg
from jaxpne.apps.playback.arm_chain import revolute_joints, tool0_in_base_batch
from jaxpne.apps.playback.keyframes import Timeline, ease


def sample_times(duration: float, fps: int) -> np.ndarray:
    """``0, 1/fps, ...`` up to and including ``duration`` exactly."""
    n = max(1, math.ceil(duration * fps - 1e-9))
    return np.minimum(np.arange(n + 1) / fps, duration)


def keep_changes(values: np.ndarray, atol: float = 1e-6) -> np.ndarray:
    """Indices of keys to keep from ``values[T, ...]``: the ends and every key that differs from a neighbour."""
    values = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
    if len(values) <= 2:
        return np.arange(len(values))
    same = np.all(np.abs(np.diff(values, axis=0)) <= atol, axis=1)  # [T-1]: key i+1 equals key i
    keep = np.ones(len(values), dtype=bool)
    keep[1:-1] = ~(same[:-1] & same[1:])
    return np.flatnonzero(keep)


def matrix_quaternion_xyzw(matrix: np.ndarray) -> np.ndarray:
    """three.js order (x, y, z, w) of a rotation matrix's quaternion."""
    import meshcat.transformations as mtf

    w, x, y, z = mtf.quaternion_from_matrix(matrix)
    return np.array([x, y, z, w])


def matrix_quaternions_xyzw(matrices: np.ndarray) -> np.ndarray:
    """``[T, 4]``: :func:`matrix_quaternion_xyzw` of each of ``matrices[T, 4, 4]`` (rotations), all
    at once: Shepperd's method, from the largest of w², x², y², z² (four times each is
    1 + trace, 1 + 2 m_ii - trace), so no division is by a small number; w >= 0, as Meshcat gives."""
    m = np.asarray(matrices, dtype=np.float64)[:, :3, :3]
    trace = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    squares = np.stack([1.0 + trace, 1.0 + 2 * m[:, 0, 0] - trace, 1.0 + 2 * m[:, 1, 1] - trace,
                        1.0 + 2 * m[:, 2, 2] - trace], axis=1)  # 4 w², 4 x², 4 y², 4 z²
    pick = np.argmax(squares, axis=1)
    root = np.sqrt(np.maximum(squares[np.arange(len(m)), pick], 0.0))  # 2 |component|
    d = {"zy": m[:, 2, 1] - m[:, 1, 2], "xz": m[:, 0, 2] - m[:, 2, 0], "yx": m[:, 1, 0] - m[:, 0, 1],
         "xy": m[:, 0, 1] + m[:, 1, 0], "xz+": m[:, 0, 2] + m[:, 2, 0], "yz": m[:, 1, 2] + m[:, 2, 1]}
    rows = {  # (w, x, y, z) times 2·root, by which component is largest
        0: (root * root, d["zy"], d["xz"], d["yx"]),
        1: (d["zy"], root * root, d["xy"], d["xz+"]),
        2: (d["xz"], d["xy"], root * root, d["yz"]),
        3: (d["yx"], d["xz+"], d["yz"], root * root),
    }
    q = np.empty((len(m), 4))
    for k, parts in rows.items():
        at = pick == k
        q[at] = np.stack([p[at] for p in parts], axis=1) / (2.0 * root[at, None])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0.0] *= -1.0
    return q[:, [1, 2, 3, 0]]


def continuous_quaternions(quats: np.ndarray) -> np.ndarray:
    """Flip signs so consecutive quaternions have a non-negative dot product (same rotations): each
    quaternion keeps or flips the sign its predecessor got, by the sign of their dot product."""
    quats = np.asarray(quats, dtype=np.float64)
    if len(quats) < 2:
        return quats.copy()
    flips = np.where(np.einsum("ij,ij->i", quats[1:], quats[:-1]) < 0, -1.0, 1.0)
    signs = np.concatenate([[1.0], np.cumprod(flips)])
    return quats * signs[:, None]


def bearing_poses(timeline: Timeline, bearing: str, times: np.ndarray) -> np.ndarray:
    """``[T, 4, 4]``: ``timeline.bearing_pose`` at every time of ``times`` (sorted), all at once:
    held, one batched forward kinematics per holder over all the times it holds the bearing;
    resting or sliding, the segment's poses (each segment is one run of the sorted times)."""
    times = np.asarray(times, dtype=np.float64)
    out = np.empty((len(times), 4, 4))
    segments = timeline.bearings[bearing]
    index = timeline.segment_index(bearing, times)
    holders = np.array([seg.holder or "" for seg in segments])[index]
    for robot in set(holders.tolist()) - {""}:
        at = np.flatnonzero(holders == robot)
        offsets = np.stack([seg.offset if seg.holder == robot else np.eye(4) for seg in segments])
        tool0 = timeline.robot_bases[robot] @ tool0_in_base_batch(timeline.q_at(robot, times[at]))
        out[at] = tool0 @ offsets[index[at]]
    for run in np.split(np.arange(len(times)), np.flatnonzero(np.diff(index)) + 1):
        seg = segments[index[run[0]]] if len(run) else None
        if seg is None or seg.holder is not None:
            continue
        if seg.end_pose is None or seg.slide_end is None or seg.slide_end <= seg.start:
            out[run] = seg.pose
        else:
            s = ease((times[run] - seg.start) / (seg.slide_end - seg.start))
            out[run] = seg.pose
            out[run, :3, 3] = seg.pose[:3, 3] + s[:, None] * (seg.end_pose[:3, 3] - seg.pose[:3, 3])
    return out


def _track(clip, name: str, jstype: str, frames: np.ndarray, values):
    from meshcat.animation import AnimationTrack

    clip.tracks[name] = AnimationTrack(name, jstype, [float(f) for f in frames], list(values))


def _bool_keys(end: float, switches: list[tuple[float, bool]], initial: bool) -> tuple[list[float], list[bool]]:
    times, values = [0.0], [initial]
    for t, v in switches:
        if t <= 0.0:
            values[0] = v
        else:
            times.append(t)
            values.append(v)
    times.append(end)
    values.append(values[-1])
    return times, values


def build_animation(vis, timeline: Timeline, fps: int = 30):
    """The whole plan as one ``meshcat.animation.Animation`` on the nodes of :mod:`scene_graph`."""
    from meshcat.animation import Animation, AnimationClip

    if fps < 1:
        raise ValueError(f"fps must be >= 1, got {fps}")
    anim = Animation(default_framerate=fps)
    times = sample_times(timeline.duration, fps)
    frames = times * fps

    def clip_for(path: str):
        clip = AnimationClip(fps=fps)
        anim.clips[vis[path].path] = clip
        return clip

    for robot in timeline.robots:
        q = timeline.q_at(robot, times)  # [T, 6]
        paths = sg.joint_paths(robot)
        for k, joint in enumerate(revolute_joints()):
            quats = np.stack([np.zeros_like(q[:, k]), np.zeros_like(q[:, k]), np.sin(q[:, k] / 2), np.cos(q[:, k] / 2)], 1)
            keep = keep_changes(quats)
            _track(clip_for(paths[joint.name]), "quaternion", "quaternion", frames[keep], quats[keep].tolist())
    for bearing in timeline.bearings:
        poses = bearing_poses(timeline, bearing, times)
        position = poses[:, :3, 3]
        quats = continuous_quaternions(matrix_quaternions_xyzw(poses))
        clip = clip_for(sg.bearing_path(bearing))
        keep = keep_changes(position)
        _track(clip, "position", "vector3", frames[keep], position[keep].tolist())
        keep = keep_changes(quats)
        _track(clip, "quaternion", "quaternion", frames[keep], quats[keep].tolist())
        for face in FACES:
            shown = [t for t, b, f in timeline.faces if b == bearing and f == face]
            t_keys, values = _bool_keys(timeline.duration, [(min(shown), True)] if shown else [], False)
            _track(clip_for(sg.face_path(bearing, face)), "visible", "boolean", np.array(t_keys) * fps, values)
    labels = step_labels(timeline)
    switches: list[list[tuple[float, bool]]] = [[] for _ in labels.panels]
    steps = timeline.steps
    for k, step in enumerate(steps):  # a run of steps with one label: shown at its start, hidden at its end
        panel = labels.of_step[k]
        if k == 0 or labels.of_step[k - 1] != panel:
            switches[panel].append((step.start, True))
        if k < len(steps) - 1 and labels.of_step[k + 1] != panel:
            switches[panel].append((step.end, False))
    for panel, keys in enumerate(switches):
        t_keys, values = _bool_keys(timeline.duration, keys, False)
        _track(clip_for(sg.label_path(panel)), "visible", "boolean", np.array(t_keys) * fps, values)
    return anim


@dataclass(frozen=True)
class StepLabels:
    """The distinct labels of a plan's steps (first use first) and the label of each step."""

    panels: list[sg.LabelText]
    of_step: list[int]


def step_labels(timeline: Timeline) -> StepLabels:
    """Each step's label: its action name and ``IK miss`` when IK found no solution for it. The step
    number is in the HTML overlay, so a label depends on the action alone and a repeated action
    shares its panel."""
    panels: dict[sg.LabelText, int] = {}
    of_step = [panels.setdefault(sg.LabelText(s.name, "IK miss" if s.infeasible else ""), len(panels))
               for s in timeline.steps]
    return StepLabels(list(panels), of_step)


_OVERLAY = """
<div id="jaxpne-step" style="position:fixed;left:10px;top:10px;z-index:10;padding:6px 10px;
  background:rgba(255,255,255,0.88);font:15px/1.3 monospace;border-radius:4px;pointer-events:none"></div>
<script>
(function () {{
  var steps = {steps};
  var stepSeconds = {step_s};
  var box = document.getElementById("jaxpne-step");
  function show() {{
    var t = (window.viewer && viewer.animator) ? viewer.animator.time : 0;
    var k = Math.max(0, Math.min(steps.length - 1, Math.floor(t / stepSeconds + 1e-9)));
    var text = steps.length ? (k + 1) + "/" + steps.length + "  " + steps[k] : "";
    if (box.textContent !== text) box.textContent = text;
    box.dataset.step = String(k);
    requestAnimationFrame(show);
  }}
  show();
}})();
</script>
"""


def overlay_html(timeline: Timeline) -> str:
    names = [s.name + ("  [IK miss]" if s.infeasible else "") for s in timeline.steps]
    # json.dumps escapes quotes; "</" must not end the script early
    return _OVERLAY.format(steps=json.dumps(names).replace("</", "<\\/"), step_s=repr(timeline.action_s))


def with_overlay(page: str, timeline: Timeline, title: str) -> str:
    """Insert the step overlay and a title into Meshcat's static page."""
    marker = "</body>"
    if marker not in page:
        raise ValueError("unexpected Meshcat static HTML: no </body>")
    page = page.replace("<title>MeshCat</title>", f"<title>{html.escape(title)}</title>", 1)
    head, tail = page.rsplit(marker, 1)
    return head + overlay_html(timeline) + marker + tail
