"""Playback in a real browser: headless Debian Chromium driven by Playwright (``pytest -m browser``).

Needs ``/usr/bin/chromium`` (``apt-get install chromium``) and the ``playwright`` Python package; never
``playwright install``. The network is blocked: the exported HTML must load from the file alone, the
live viewer from its 127.0.0.1 server alone. Every Meshcat server is stopped, also when a test fails.

The plan is the one ``jaxpne plan --bearings 2 --json`` found (21 steps, kept as it was written:
indices in ``plan``, names in ``plan_names``).

Set ``JAXPNE_PLAYBACK_SHOTS=DIR`` to keep the screenshots of the exported b = 2 plan as
``DIR/playback-{start,middle,end}.png`` (how ``docs/`` got them).
"""

from __future__ import annotations

import io
import json
import os
import socket
import time
from pathlib import Path

import numpy as np
import pytest

from jaxpne.apps.playback import meshcat_server, prepare, publish
from jaxpne.apps.playback import scene_graph as sg
from jaxpne.apps.playback.animation import step_labels
from jaxpne.apps.playback.plan_input import load_plan
from jaxpne.apps.playback.replay import DEFAULT_ACTION_S

pytestmark = pytest.mark.browser

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
VIEWPORT = {"width": 960, "height": 640}
PLAN = Path(__file__).parent / "data" / "plan-b2-found.json"  # `jaxpne plan --bearings 2 --json` output
FPS = 30

# a node by path without creating it (SceneNode.find would create missing nodes)
NODE_JS = """
window.__pbNode = function (path) {
  if (!window.viewer) return null;
  let node = viewer.scene_tree;
  for (const name of path) { node = node.children[name]; if (!node) return null; }
  return node;
};
window.__pbWorld = function (path) {
  const node = window.__pbNode(path);
  if (!node) return null;
  node.object.updateWorldMatrix(true, false);
  return Array.from(node.object.matrixWorld.elements);
};
"""


def js_path(path: str) -> list[str]:
    """Meshcat path of a playback node, split as the viewer's scene tree names it."""
    return ["meshcat"] + [p for p in path.split("/") if p]


@pytest.fixture(scope="module")
def plan():
    return load_plan(PLAN)


@pytest.fixture(scope="module")
def playback(plan):
    return prepare(plan.names, plan.num_bearings, action_s=DEFAULT_ACTION_S)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} not found: apt-get install chromium (never 'playwright install')")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")), executable_path=CHROMIUM, args=FLAGS,
            headless=True, viewport=VIEWPORT)
        try:
            yield context
        finally:
            context.close()


class ViewerPage:
    """One browser page on a Meshcat viewer, with the network restricted to ``allow(url)``."""

    def __init__(self, context, allow):
        self.page = context.new_page()
        self.errors: list[str] = []
        self.blocked: list[str] = []
        self.page.on("console", lambda m: self.errors.append(f"console: {m.text}") if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        self.page.add_init_script(NODE_JS)

        def route(r):
            if allow(r.request.url):
                r.continue_()
            else:
                self.blocked.append(r.request.url)
                r.abort()

        self.page.route("**/*", route)

    def open(self, url: str, playback, timeout_s: float = 60.0) -> float:
        """Load ``url`` and wait until every mesh and the animation are in; returns the seconds it took."""
        start = time.perf_counter()
        self.page.goto(url)
        panels = len(step_labels(playback.timeline).panels)
        meshes = [js_path(f"{sg.label_path(k)}/panel/<object>") for k in range(panels)]
        meshes += [js_path(f"{sg.bearing_path(b)}/body/<object>") for b in playback.timeline.bearings]
        meshes += [js_path(f"{sg.joint_paths(r)['tool0']}/gripper-0/<object>") for r in playback.scene.robots]
        self.page.wait_for_function(
            """(meshes) => window.viewer && viewer.animator && viewer.animator.duration > 0 &&
                 meshes.every(p => { const n = window.__pbNode(p); return n && n.object.isMesh; })""",
            arg=meshes, timeout=timeout_s * 1000)
        return time.perf_counter() - start

    def seek(self, t: float):
        self.page.evaluate(
            "(t) => { viewer.animator.play(); viewer.animator.pause(); viewer.animator.time_scrubber.setValue(t); }", t)
        # two frames: the mixer has applied the time and the renderer has drawn it
        self.page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")

    def world(self, path: str) -> np.ndarray:
        """Position of a node in the playback's (z-up) world: the viewer turns its scene y-up above /meshcat."""
        node, root = (self.page.evaluate("(p) => window.__pbWorld(p)", p) for p in (js_path(path), ["meshcat"]))
        assert node is not None, f"no node {path}"
        node, root = (np.array(m).reshape(4, 4).T for m in (node, root))  # three.js stores column-major
        return (np.linalg.inv(root) @ node)[:3, 3]

    def visible(self, path: str) -> bool:
        return self.page.evaluate("(p) => window.__pbNode(p).object.visible", js_path(path))

    def screenshot(self):
        from PIL import Image

        return Image.open(io.BytesIO(self.page.screenshot())).convert("RGB")


def assert_not_blank(image, what: str):
    pixels = np.asarray(image).reshape(-1, 3)
    colours = len(np.unique(pixels, axis=0))
    white = np.mean(np.all(pixels > 240, axis=1))
    assert colours > 300, f"{what}: only {colours} colours"
    assert white < 0.5, f"{what}: {white:.0%} white"


def changed_fraction(a, b) -> float:
    diff = np.abs(np.asarray(a, dtype=np.int16) - np.asarray(b, dtype=np.int16)).max(axis=2)
    return float(np.mean(diff > 30))


def seek_times(playback) -> dict[str, float]:
    d = playback.timeline.duration
    return {"start": 0.0, "middle": round(d / 2 * FPS) / FPS, "end": d}


def check_playback(viewer: ViewerPage, playback, shots_dir: Path | None = None):
    """Duration, the pose of every arm and bearing against the timeline, labels, markers, screenshots."""
    tl = playback.timeline
    duration = viewer.page.evaluate("viewer.animator.duration")
    assert duration == pytest.approx(len(playback.names) * DEFAULT_ACTION_S, abs=1e-6)
    images, tools = {}, {}
    for name, t in seek_times(playback).items():
        viewer.seek(t)
        tools[name] = {r: viewer.world(sg.joint_paths(r)["tool0"]) for r in playback.scene.robots}
        for robot, pos in tools[name].items():  # the browser's arm is where the timeline puts it
            np.testing.assert_allclose(pos, tl.tool0_world(robot, t)[:3, 3], atol=5e-3, err_msg=f"{robot} at {t}")
        for bearing in tl.bearings:
            np.testing.assert_allclose(viewer.world(sg.bearing_path(bearing)), tl.bearing_pose(bearing, t)[:3, 3],
                                       atol=5e-3, err_msg=f"{bearing} at {t}")
            for face in ("top", "bottom", "side1", "side2"):
                assert viewer.visible(sg.face_path(bearing, face)) == ((bearing, face) in tl.presented_at(t)), (
                    bearing, face, t)
        current = step_labels(tl).of_step[tl.step_at(t).index]
        shown = [k for k in range(len(step_labels(tl).panels)) if viewer.visible(sg.label_path(k))]
        assert shown == [current], f"label panels shown at {t}: {shown}, expected panel {current}"
        images[name] = viewer.screenshot()
        assert_not_blank(images[name], f"screenshot at {name} ({t} s)")
        if shots_dir is not None:
            images[name].save(shots_dir / f"playback-{name}.png", optimize=True)
    for a, b in (("start", "middle"), ("middle", "end"), ("start", "end")):
        assert changed_fraction(images[a], images[b]) > 0.01, f"{a} and {b} screenshots look the same"
        moved = max(np.linalg.norm(tools[a][r] - tools[b][r]) for r in tools[a])
        assert moved > 0.05, f"no arm moved between {a} and {b}"
    assert viewer.errors == [], viewer.errors


def listening_addresses(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp*) of the sockets listening on ``port``."""
    out = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        with open(table) as f:
            for line in f.read().splitlines()[1:]:
                fields = line.split()
                address, _, hex_port = fields[1].rpartition(":")
                if int(hex_port, 16) == port and fields[3] == "0A":  # 0A = LISTEN
                    out.add(address)
    return out


def port_is_free(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) != 0


def test_exported_html_plays_offline(browser, playback, plan, tmp_path):
    assert len(plan.names) == json.loads(PLAN.read_text())["L"] == 21 and plan.num_bearings == 2
    from jaxpne.cli import main

    out = tmp_path / "plan-b2.html"
    free_before = [port for port in (7000, 6000) if port_is_free(port)]  # another process may hold them
    assert main(["replay", str(PLAN), "--html", str(out)]) == 0
    size = out.stat().st_size
    assert 1e6 < size < 1e6 + 60e3 * playback.timeline.duration, f"{size} bytes"
    assert all(port_is_free(port) for port in free_before), "the export left its Meshcat server running"
    viewer = ViewerPage(browser, allow=lambda url: url.startswith("file:"))
    viewer.open(out.as_uri(), playback)
    shots = os.environ.get("JAXPNE_PLAYBACK_SHOTS")
    if shots:
        Path(shots).mkdir(parents=True, exist_ok=True)
    check_playback(viewer, playback, Path(shots) if shots else None)
    # the overlay names the step the animation clock is in
    viewer.seek(seek_times(playback)["middle"])
    expected = playback.timeline.step_at(seek_times(playback)["middle"])
    assert viewer.page.text_content("#jaxpne-step") == f"{expected.index + 1}/{len(plan.names)}  {expected.name}"
    assert viewer.blocked == [], f"the page asked the network for {viewer.blocked[:3]}"
    viewer.page.close()


def test_live_viewer_plays(browser, playback):
    with meshcat_server() as vis:
        proc = vis.window.server_proc
        publish(vis, playback, FPS)
        url = vis.url()
        assert url.startswith("http://127.0.0.1:")
        port = int(url.split(":")[2].split("/")[0])
        if os.path.exists("/proc/net/tcp"):  # the viewer is reachable from this machine only
            assert listening_addresses(port) == {"0100007F"}, listening_addresses(port)
        viewer = ViewerPage(browser, allow=lambda u: u.startswith(("http://127.0.0.1:", "ws://127.0.0.1:")))
        try:
            viewer.open(url, playback)
            check_playback(viewer, playback)
            assert viewer.blocked == [], f"the page asked the network for {viewer.blocked[:3]}"
        finally:
            viewer.page.close()
    assert proc.poll() is not None, "the Meshcat server outlived its context"
    assert port_is_free(port)


def test_server_is_stopped_when_the_body_fails():
    with pytest.raises(RuntimeError, match="boom"):
        with meshcat_server() as vis:
            proc = vis.window.server_proc
            raise RuntimeError("boom")
    assert proc.poll() is not None and vis.window.zmq_socket.closed


def test_exported_html_shows_a_planned_step(browser, tmp_path):
    """``jaxpne motion`` then ``jaxpne replay --traj``: in the browser the arm passes through the planned
    waypoints of a step (not the interpolation between IK solutions)."""
    from jaxpne.cli import main
    from jaxpne.apps.cmd.motion_cmd import load_trajectory
    from jaxpne.apps.playback.keyframes import TO_APPROACH

    plan_file = Path(__file__).parent / "data" / "plan-b1-found.json"  # `jaxpne plan --bearings 1 --json`
    traj_file, out = tmp_path / "traj.json", tmp_path / "planned.html"
    assert main(["motion", str(plan_file), "--out", str(traj_file)]) == 0
    assert main(["replay", str(plan_file), "--traj", str(traj_file), "--html", str(out)]) == 0
    plan = load_plan(plan_file)
    traj = load_trajectory(traj_file, len(plan.names))
    planned = prepare(plan.names, plan.num_bearings, trajectory=traj)
    unplanned = prepare(plan.names, plan.num_bearings)
    viewer = ViewerPage(browser, allow=lambda url: url.startswith("file:"))
    viewer.open(out.as_uri(), planned)
    # the step with the most transit waypoints; every waypoint's time on the 30 fps grid
    k = max(range(len(traj["steps"])), key=lambda i: sum(p.startswith("transit") for p in traj["steps"][i]["phases"]))
    step, s = planned.timeline.steps[k], traj["steps"][k]
    robot = s["robots"][0]
    times = [step.start + (step.end - step.start) * f for f in np.linspace(0.0, TO_APPROACH + 0.2, 9)]
    off_interpolation = 0.0
    for t in (round(t * FPS) / FPS for t in times):
        viewer.seek(t)
        pos = viewer.world(sg.joint_paths(robot)["tool0"])
        np.testing.assert_allclose(pos, planned.timeline.tool0_world(robot, t)[:3, 3], atol=5e-3, err_msg=f"{robot} at {t}")
        off_interpolation = max(off_interpolation, np.linalg.norm(pos - unplanned.timeline.tool0_world(robot, t)[:3, 3]))
    assert off_interpolation > 0.01, "the planned step looks like the interpolated one"
    assert viewer.errors == [] and viewer.blocked == []
    viewer.page.close()
