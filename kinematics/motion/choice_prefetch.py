"""The next step's grasp choice found in a child process while this step's transits are planned.

A step's motion is a grasp choice (:func:`kinematics.motion.step_motion.grasp_choices`: IK branches,
approach poses, their collision checks, a handover's joint search) and then the transits to it (OMPL)
and the checks of the approach and retreat; the next step starts where this one's retreat ends, the
approach configurations of its choice. So once a step's first choice is known, the next step's
first choice can be found on the other core while this step's transits are planned, assuming the
transits to the first choice succeed (they do for nearly every step). :class:`ChoicePrefetch` asks
the child for it; :meth:`ChoicePrefetch.take` hands it over only for a request whose start is
bit for bit the one it was asked with, else ``None`` and the caller finds the choice itself. The
child runs the same function on the same scene and settings, so a choice taken from it is the one
the caller would have found: the motion is the same, with or without the child.
"""

from __future__ import annotations

import multiprocessing
from dataclasses import replace

import numpy as np

from kinematics.motion.collision import CollisionModel
from kinematics.motion.step_motion import MotionPlanningError, MotionSettings, StepRequest, grasp_choices

_MODEL: list = []  # the child's collision model and settings (built once by _start)


def _start(scene, settings: MotionSettings) -> None:
    _MODEL[:] = [CollisionModel(scene), settings]


def _first_choice(step: StepRequest):
    model, settings = _MODEL
    return first_choice(model, step, settings)


def first_choice(model: CollisionModel, step: StepRequest, settings: MotionSettings) -> dict | None:
    """The first of :func:`grasp_choices`, or ``None`` when there is none (``plan_step`` then raises
    the error itself)."""
    try:
        return next(grasp_choices(model, step, settings))
    except MotionPlanningError:
        return None


def start_after(step: StepRequest, choice: dict) -> dict:
    """Every robot's configuration after ``step`` moved to ``choice`` and backed out: its moving robots
    at their approach configurations (the end of the retreat), the others where they were."""
    return {r: (np.asarray(choice[r][0], dtype=np.float64) if r in choice else q) for r, q in step.start.items()}


def _same_start(a: dict, b: dict) -> bool:
    """Bit for bit (a -0.0 joint is not a 0.0 one here)."""
    def raw(q):
        return np.asarray(q, dtype=np.float64).tobytes()
    return a.keys() == b.keys() and all(raw(a[r]) == raw(b[r]) for r in a)


class ChoicePrefetch:
    """A child process (``spawn``) with its own collision model of ``scene``, asked for one step's first
    grasp choice at a time."""

    def __init__(self, scene, settings: MotionSettings):
        self._pending = None  # (the request asked for, its answer)
        try:
            self._pool = multiprocessing.get_context("spawn").Pool(1, initializer=_start, initargs=(scene, settings))
        except OSError:  # no child to be had: the caller finds every choice itself
            self._pool = None

    def ask(self, step: StepRequest, start: dict) -> None:
        """Find the first choice of ``step`` from ``start`` (replacing an answer not taken)."""
        if self._pool is not None:
            step = replace(step, start=dict(start))
            self._pending = (step, self._pool.apply_async(_first_choice, (step,)))

    def take(self, step: StepRequest) -> dict | None:
        """The child's first choice of ``step`` if it was asked for this step from this start (waiting
        for it), else ``None``; ``None`` too when the child found none or failed."""
        pending, self._pending = self._pending, None
        if pending is None or pending[0].index != step.index or not _same_start(pending[0].start, step.start):
            return None
        try:
            return pending[1].get()
        except Exception:  # a child that died: only the speed-up is lost
            return None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None
