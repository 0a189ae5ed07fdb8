"""The playback API: plan -> timeline -> Meshcat scene + animation -> HTML file and/or live viewer."""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from jaxpne.core.inputs import write_output_bytes
from jaxpne.problems.bearing import bearing_task
from jaxpne.core.inputs import write_output_bytes
from jaxpne.apps.playback.animation import build_animation, step_labels, with_overlay
from jaxpne.apps.playback.keyframes import Timeline, build_timeline
from jaxpne.apps.playback.plan_input import initial_spots, valid_plan_indices
from jaxpne.apps.playback.scene_graph import draw_scene
from jaxpne.apps.playback.server import meshcat_server
from kinematics.cell.global_actions import global_actions
from kinematics.ik.batched_ik import solve_feasibility
from kinematics.cell.scene import Scene, load_scene

DEFAULT_ACTION_S = 2.5  # seconds per plan step


@dataclass(frozen=True, eq=False)
class Playback:
    """A checked plan and its motion in a scene, ready to draw."""

    names: tuple[str, ...]
    num_bearings: int
    scene: Scene
    timeline: Timeline

    @property
    def infeasible_steps(self) -> list[tuple[int, str, tuple[str, ...]]]:
        """``(1-based step, action, failing global actions)`` for steps whose IK missed."""
        return [(s.index + 1, s.name, s.infeasible) for s in self.timeline.steps if s.infeasible]


@dataclass(frozen=True)
class ReplayResult:
    playback: Playback
    html_path: Path | None
    html_bytes: int | None
    url: str | None  # the live viewer's URL (None when not served)


def prepare(plan_names: Sequence[str], num_bearings: int, scene: Scene | str | Path | None = None,
            action_s: float = DEFAULT_ACTION_S, use_cache: bool = True, trajectory: dict | None = None) -> Playback:
    """Validate the plan on the bearing task and turn it into motion.

    ``scene``: a :class:`kinematics.cell.scene.Scene`, a scene file path, or ``None`` (the shipped cell).
    Joint solutions come from the scene's batched-IK feasibility table (disk-cached); with
    ``trajectory`` (a loaded ``jaxpne motion`` file) the arms follow its planned paths instead
    (:mod:`jaxpne.apps.playback.planned`).
    """
    scene = scene if isinstance(scene, Scene) else load_scene(scene)
    task = bearing_task(num_bearings)
    names = tuple(task.action_names[a] for a in valid_plan_indices(task, list(plan_names)))
    table = solve_feasibility(scene, global_actions(scene, num_bearings), use_cache=use_cache)
    timeline = build_timeline(names, scene, num_bearings, dict(zip(table.names, table.q)), initial_spots(task),
                              action_s=action_s, feasible=table.by_name(),
                              targets_in_base=dict(zip(table.names, table.targets)))
    if trajectory is not None:
        from jaxpne.apps.playback.planned import with_planned_tracks

        timeline = with_planned_tracks(timeline, trajectory)
    return Playback(names, num_bearings, scene, timeline)


def publish(vis, playback: Playback, fps: int = 30, bar=None, label_pngs: dict | None = None) -> None:
    """Draw the scene on ``vis`` and set the plan's animation (playing); ``bar``: a progress bar
    ticked after each of the two; ``label_pngs``: step-label panels rendered beforehand (label -> PNG bytes)."""
    tl = playback.timeline
    draw_scene(vis, playback.scene, playback.num_bearings, tl.bearings, step_labels(tl).panels,
               label_pngs=label_pngs)
    if bar is not None:
        bar.update()
        bar.set_description_str("building the animation")
    vis.set_animation(build_animation(vis, tl, fps), play=True, repetitions=1)
    if bar is not None:
        bar.update()


def static_page(vis, playback: Playback) -> str:
    """The self-contained HTML of what ``vis`` shows (needs :func:`publish` first)."""
    title = f"jaxpne playback: {len(playback.names)} steps, b = {playback.num_bearings}"
    return with_overlay(vis.static_html(), playback.timeline, title)


def serve_forever(url: str, out=None) -> None:
    """Keep the live viewer up until Ctrl-C (SIGTERM ends it too, via the server context)."""
    print(f"live viewer at {url} (Ctrl-C to stop)", file=out or sys.stdout, flush=True)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass


def replay(plan_names: Sequence[str], num_bearings: int, html: str | Path | None = None, live: bool = False,
           scene: Scene | str | Path | None = None, fps: int = 30, action_s: float = DEFAULT_ACTION_S, out=None,
           trajectory: dict | None = None, progress: bool = False, label_pngs: dict | None = None) -> ReplayResult:
    """Play a plan back: write ``html`` (self-contained file) and/or serve it live until Ctrl-C.

    With neither, only checks the plan and builds the motion (no server is started). ``progress``:
    a progress bar on standard error, one tick per stage (motion, server, scene, animation, page, file).
    ``label_pngs``: step-label panels rendered beforehand (:mod:`jaxpne.apps.playback.label_prefetch`).
    """
    from tqdm import tqdm

    out = out or sys.stdout  # looked up per call (tests and callers redirect sys.stdout)
    # motion; server, scene, animation (shown); page, file (written)
    stages = 1 + (3 if html is not None or live else 0) + (2 if html is not None else 0)
    with tqdm(total=stages, disable=not progress, file=sys.stderr, unit="stage", leave=False, mininterval=0,
              bar_format="jaxpne: replay {desc}: {n}/{total} stages |{bar:20}| {elapsed}") as bar:
        bar.set_description_str(f"checking {len(plan_names)} steps, solving IK, building the motion")
        playback = prepare(plan_names, num_bearings, scene, action_s, trajectory=trajectory)
        bar.update()
        for step, name, bad in playback.infeasible_steps:
            print(f"warning: step {step} {name}: IK found no solution for {', '.join(bad)}; "
                  "the arm shows its closest configuration", file=out)
        if html is None and not live:
            return ReplayResult(playback, None, None, None)
        html_path = html_bytes = url = None
        with meshcat_server() as vis:
            bar.update()
            bar.set_description_str("drawing the scene and the step labels")
            publish(vis, playback, fps, bar, label_pngs)
            url = vis.url()
            if html is not None:
                bar.set_description_str("building the page")
                data = static_page(vis, playback).encode("utf-8")
                bar.update()
                bar.set_description_str("writing the file")
                html_path = write_output_bytes(html, data, "--html")
                bar.update()
                html_bytes = len(data)
            bar.close()
            if html_path is not None:
                print(f"wrote {html_path} ({html_bytes / 1e6:.2f} MB, {playback.timeline.duration:.1f} s of "
                      f"animation, {len(playback.names)} steps)", file=out)
            if live:
                serve_forever(url, out)
    return ReplayResult(playback, html_path, html_bytes, url)
