"""Batched IK feasibility of all global actions in one pytorch-kinematics solve, cached on disk.

Rule (shared with the oracle :func:`kinematics.ik.analytic_ik.feasible`): a target is feasible iff some
joint configuration within the limits, with the elbow away from the stretched singularity
(``|q3| >= min_abs_elbow``), puts tool0 within ``pos_tol`` (m) and ``rot_tol`` (rad) of it. A global
action is feasible iff one of its candidate targets (grasp spins about the bearing axis, see
:mod:`kinematics.cell.global_actions`) is; all candidates of all global actions go through one solve.

The solver runs in float32 (fast); every retry's final configuration is re-checked with the float64
DH forward kinematics, so the reported errors and the verdict do not depend on float32 round-off.
Revolute joints are wrapped into ``(-pi, pi]``: FK is unchanged and, with the UR3e limits
(``+-2 pi``, elbow ``+-pi``), every wrapped configuration is inside the limits.

Any other arm (a :class:`kinematics.model.urdf_robot.RobotModel` from its URDF, 6 or 7 joints) goes
through the same solver with its own chain and the URDF's joint limits: the library keeps the
solutions inside them (2 pi shifts towards the middle of the range, then clamped refinement steps),
the verdict is re-checked with the model's float64 forward kinematics, and the rule is "within the
limits and the tolerances" (the elbow band is the UR's stretched singularity; it applies where the
UR3e's closed form applies, :func:`kinematics.ik.analytic_ik.applies`). Robots with different
chains are solved in one call per chain.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.metadata
import json
import os
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from kinematics.ik import analytic_ik
from kinematics.ik.feasibility_table import FeasibilityTable
from kinematics.model import transforms as tf
from kinematics.model import ur3e


@dataclass(frozen=True)
class SolverSettings:
    """Batched-IK settings (part of the cache key). Defaults: the measured all-converging setting."""

    lr: float = 1.0
    max_iterations: int = 20
    num_retries: int = 32
    seed: int = 0  # retry seeds are drawn once, from this seed, when the solver is built
    pos_tol: float = 1e-3
    rot_tol: float = 1e-2
    min_abs_elbow: float = 0.1
    early_stopping_any_converged: bool = True
    early_stopping_no_improvement: str | None = "all"
    # torch intra-op threads during the solve (restored afterwards). 1 by default: the batch is small
    # and, measured on the 2-core dev VM, the first multi-threaded call of a process costs ~5 s of
    # thread-pool start-up while one thread solves b = 9 (all candidates) in ~0.5 s. None keeps torch's setting.
    num_threads: int | None = 1
    # Leave out of the batch every extra grasp candidate (all but a global action's first) whose tool0
    # lies beyond the arm's reach bound (|a2| + |a3| + d4 + d5 + d6 from the shoulder, plus pos_tol):
    # no configuration reaches it, so its verdict (infeasible) is exact without IK. The first candidate
    # always goes through IK, so every global action keeps a best-effort q. False: solve all.
    prune_beyond_reach: bool = True


@dataclass(frozen=True)
class IKResult:
    """Per target: ``feasible bool[N]``, ``q float64[N, 6]`` (best retry), ``pos_err``, ``rot_err`` ``[N]``."""

    feasible: np.ndarray
    q: np.ndarray
    pos_err: np.ndarray
    rot_err: np.ndarray


# tool0 never gets farther than this from the shoulder point (0, 0, d1) (triangle inequality over
# the links: upper arm, forearm and the three wrist offsets)
REACH_BOUND = abs(ur3e.A2) + abs(ur3e.A3) + ur3e.D4 + ur3e.D5 + ur3e.D6


def beyond_reach(targets_in_base: np.ndarray, pos_tol: float, model=None) -> np.ndarray:
    """``bool[N]``: tool0 targets ``[N, 4, 4]`` (robot base_link) that no configuration gets within ``pos_tol`` of.

    ``model``: the arm (default the UR3e, with the DH bound above); any other arm uses its URDF's
    bound (:attr:`kinematics.model.urdf_robot.RobotModel.reach_bound` round its first joint)."""
    if model is None or analytic_ik.applies(model):
        shoulder, bound = np.array([0.0, 0.0, ur3e.D1]), REACH_BOUND
    else:
        shoulder, bound = model.shoulder, model.reach_bound
    return np.linalg.norm(targets_in_base[:, :3, 3] - shoulder, axis=-1) > bound + pos_tol


IK_REGULARIZATION = 1e-6  # the solver's lambda (BatchedIK says why); part of the solver, not a setting


class BatchedIK:
    """A reusable float32 ``PseudoInverseIK`` for one arm (the UR3e by default) with fixed, seeded
    retry configurations."""

    def __init__(self, settings: SolverSettings = SolverSettings(), model=None):
        import pytorch_kinematics as pk
        import torch

        self.settings = settings
        self.model = model = model or ur3e.model()
        self.ur = analytic_ik.applies(model)  # the UR3e's chain: its wrapping and rule (module doc)
        self._torch = torch
        self._pk = pk
        chain = model.serial_chain(torch.float32)
        low = torch.tensor(model.lower, dtype=torch.float32)
        high = torch.tensor(model.upper, dtype=torch.float32)
        gen = torch.Generator().manual_seed(settings.seed)
        retries = torch.rand(settings.num_retries, model.dof, generator=gen, dtype=torch.float32) * (high - low) + low
        self.retry_configs = retries
        self._solver = self._make_solver(chain, retries, low, high, enforce=False)
        self._rescues = []
        if not self.ur:
            # Another arm's limits bind. The first pass runs unconstrained (2 pi shifts towards the
            # middle of each range afterwards, below); a target no retry solves inside the limits gets
            # further passes (if some retry reached it outside the limits) with fresh seeds, 4x the
            # retries and 2x the iterations: first with the
            # library's limit enforcement (2 pi shifts, then clamped refinement steps), then without,
            # then projected onto the limits after every step: many times the cost per target, paid
            # by the few left (docs/kinematics.md, "Any arm").
            for k, enforce, clamp in ((1, True, False), (2, False, False), (3, False, True)):
                gen = torch.Generator().manual_seed(settings.seed + k)
                more = torch.rand(4 * settings.num_retries, model.dof, generator=gen, dtype=torch.float32) * (high - low) + low
                self._rescues.append(self._make_solver(chain, more, low, high, enforce,
                                                       2 * settings.max_iterations, clamp))

    def _make_solver(self, chain, retries, low, high, enforce: bool, iterations: int | None = None,
                     clamp: bool = False):
        settings, pk = self.settings, self._pk
        extra = {"clamp_to_limits": True} if clamp else {}  # the library's default otherwise (off)
        return pk.PseudoInverseIK(
            chain,
            retry_configs=retries,
            joint_limits=self._torch.stack([low, high], dim=1),
            pos_tolerance=settings.pos_tol,
            rot_tolerance=settings.rot_tol,
            max_iterations=iterations or settings.max_iterations,
            lr=settings.lr,
            early_stopping_any_converged=settings.early_stopping_any_converged,
            early_stopping_no_improvement=settings.early_stopping_no_improvement,
            enforce_joint_limits=enforce,  # UR3e: wrapping (below) keeps every solution inside the limits
            # The damped least-squares step solves (J J^T + lambda I + mu I) dq = dx, mu = damping * |dx|^2.
            # A retry that lands exactly on its target (dx = 0) at a singular configuration leaves the
            # library's lambda = 1e-9 below float32's resolution of J J^T: a singular matrix, and
            # torch.linalg.solve raises for the whole batch (seen on 600 random targets). lambda = 1e-6
            # is above float32's epsilon times |J J^T| ~ 1, and far below what moves a converging step.
            regularlization=IK_REGULARIZATION,
            **extra,
        )

    def solve(self, targets: np.ndarray, groups: np.ndarray | None = None) -> IKResult:
        """Solve ``[N, 4, 4]`` tool0 targets given in the robot's ``base_link`` frame.

        ``groups[N]`` (optional): targets of one group are alternatives (the candidates of one global
        action); the rescue passes of the general path skip a group once one of its targets is solved."""
        torch, s = self._torch, self.settings
        targets = np.asarray(targets, dtype=np.float64)
        n, dof = targets.shape[0], self.model.dof
        if n == 0:
            empty = np.zeros(0)
            return IKResult(np.zeros(0, dtype=bool), np.zeros((0, dof)), empty, empty)
        threads = torch.get_num_threads()
        if s.num_threads:
            torch.set_num_threads(s.num_threads)
        try:
            q_all = self._run(self._solver, targets)
            if self.ur:
                return evaluate_retries(tf.wrap_angle(q_all), targets, s)
            q_all = self._shift_into_limits(q_all.astype(np.float64))
            out = evaluate_retries(q_all, targets, s, self.model)
            # rescued: the targets some retry reached within tolerance, but only outside the limits
            # (every first-pass miss on 2 x 2000 Panda targets reachable by construction was one);
            # a target no retry got near is left as infeasible, as on the UR3e path
            pos, rot = tf.pose_errors(self.model.forward_kinematics(q_all), targets[:, None])
            outside = ((pos < s.pos_tol) & (rot < s.rot_tol)).any(axis=1) & ~out.feasible
            for rescue in self._rescues:
                unsolved = ~out.feasible & outside
                if groups is not None:
                    unsolved &= ~np.isin(groups, groups[out.feasible])
                left = np.flatnonzero(unsolved)
                if not left.size:
                    break
                q_again = self._shift_into_limits(self._run(rescue, targets[left]).astype(np.float64))
                again = evaluate_retries(q_again, targets[left], s, self.model)
                better = again.feasible | (again.pos_err / s.pos_tol + again.rot_err / s.rot_tol
                                           < out.pos_err[left] / s.pos_tol + out.rot_err[left] / s.rot_tol)
                for name in ("feasible", "q", "pos_err", "rot_err"):
                    getattr(out, name)[left[better]] = getattr(again, name)[better]
            return out
        finally:
            torch.set_num_threads(threads)

    def _run(self, solver, targets: np.ndarray) -> np.ndarray:
        """``[N, R, dof]`` (the solver's float32): every retry's final configuration for ``targets[N, 4, 4]``."""
        goal = self._pk.Transform3d(matrix=self._torch.tensor(targets, dtype=self._torch.float32))
        sol = solver.solve(goal)
        return sol.solutions.detach().numpy().reshape(len(targets), -1, self.model.dof)

    def _shift_into_limits(self, q: np.ndarray) -> np.ndarray:
        """Each revolute joint shifted by the multiple of 2 pi that brings it nearest the middle of its
        range (FK unchanged); prismatic joints as they are."""
        m = self.model
        centre = (m.lower + m.upper) / 2
        turn = np.array([0.0 if j.prismatic else 2 * np.pi for j in m.moving])
        k = np.round(np.divide(centre - q, turn, out=np.zeros_like(q), where=turn > 0))
        return q + k * turn


def evaluate_retries(q_all: np.ndarray, targets: np.ndarray, s: SolverSettings, model=None) -> IKResult:
    """Verdict from candidate configurations ``q_all[N, R, dof]`` for ``targets[N, 4, 4]`` (float64 FK).

    ``model``: ``None`` for the UR3e (DH FK, its limits and the elbow band), else the arm whose
    float64 FK and URDF limits decide (no elbow band)."""
    if model is not None:
        fk = model.forward_kinematics(q_all)
        pos_err, rot_err = tf.pose_errors(fk, targets[:, None])
        valid = (pos_err < s.pos_tol) & (rot_err < s.rot_tol) & model.within_limits(q_all)
        score = pos_err / s.pos_tol + rot_err / s.rot_tol + np.where(valid, 0.0, 1e6)
        best = np.argmin(score, axis=1)
        rows = np.arange(q_all.shape[0])
        return IKResult(valid.any(axis=1), q_all[rows, best], pos_err[rows, best], rot_err[rows, best])
    fk = ur3e.dh_forward_kinematics(q_all)
    pos_err, rot_err = tf.pose_errors(fk, targets[:, None])
    valid = (
        (pos_err < s.pos_tol)
        & (rot_err < s.rot_tol)
        & ur3e.within_limits(q_all)
        & (np.abs(q_all[..., 2]) >= s.min_abs_elbow)
    )
    # best retry: a valid one if any (smallest normalised error), else the smallest error overall
    score = pos_err / s.pos_tol + rot_err / s.rot_tol + np.where(valid, 0.0, 1e6)
    best = np.argmin(score, axis=1)
    rows = np.arange(q_all.shape[0])
    return IKResult(valid.any(axis=1), q_all[rows, best], pos_err[rows, best], rot_err[rows, best])


# --- the feasibility table of a scene's global actions ---------------------------------------------
CACHE_FORMAT = "candidates-v3"  # bump when the table's meaning or the stored arrays change (3: format and key stored)


def cache_dir() -> Path | None:
    """``ik`` in the project's cache folder, or ``None`` when caches are off: the rule of
    ``jaxpne.core.caches.cache_folder`` (``$JAXPNE_CACHE_DIR``, else ``$XDG_CACHE_HOME/jaxpne``, else
    ``~/.cache/jaxpne``; ``JAXPNE_NO_CACHE=1`` turns it off), restated because kinematics imports
    nothing of jaxpne; ``tests/test_task_cache.py`` holds the two together."""
    if os.environ.get("JAXPNE_NO_CACHE", "") not in ("", "0"):
        return None
    root = os.environ.get("JAXPNE_CACHE_DIR")
    if root:
        return Path(root) / "ik"
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    return (Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache") / "jaxpne" / "ik"


_CACHE_ARRAYS = ("feasible", "q", "pos_err", "rot_err", "solved")
_reported: set[str] = set()


def _read_cache(path: Path, key: str) -> tuple[np.ndarray, ...] | None:
    """The stored arrays of the entry at ``path`` (a ``.npz`` read with ``allow_pickle=False``), or
    ``None``: absent, or unreadable, of another format or of other inputs (said once on stderr, and
    solved again: an entry is never trusted beyond its format and the full key it names)."""
    if not path.exists():
        return None
    why = None
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["format"]) != CACHE_FORMAT:
                why = f"format {str(data['format'])!r}, expected {CACHE_FORMAT!r}"
            elif str(data["inputs_sha256"]) != key:
                why = "built from other inputs than its name says"
            else:
                return tuple(data[name] for name in _CACHE_ARRAYS)
    except Exception as err:  # noqa: BLE001 - any failure to read is a bad entry, never an error
        why = f"cannot be read: {type(err).__name__}"
    if str(path) not in _reported:
        _reported.add(str(path))
        print(f"jaxpne: note: ignored the cache entry {path} ({why}); solving again", file=sys.stderr)
    return None


def _write_cache(path: Path, key: str, arrays: dict) -> None:
    """Store an entry atomically (temporary name in the folder, then renamed); skipped on failure."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        with open(tmp, "wb") as f:
            np.savez(f, format=np.array(CACHE_FORMAT), inputs_sha256=np.array(key), **arrays)
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):
            os.unlink(tmp)


def cache_key(scene_hash: str, names, targets: np.ndarray, settings: SolverSettings, candidates=None,
              robot_texts=None) -> str:
    """Hash of the format, the scene, the targets (names, all candidate poses and yaws), the solver settings.

    ``targets``: the ``[N, 4, 4]`` candidate poses solved (all global actions' candidates in order);
    ``candidates``: per global action its candidate yaws (so the grouping is part of the key);
    ``robot_texts``: the URDFs of the arms solved, in order of first use (default: the UR3e's).
    """
    h = hashlib.sha256()
    h.update(CACHE_FORMAT.encode())
    h.update(scene_hash.encode())
    h.update(json.dumps(list(names)).encode())
    h.update(json.dumps([list(map(float, c)) for c in candidates] if candidates is not None else None).encode())
    h.update(np.ascontiguousarray(np.round(targets, 12), dtype=np.float64).tobytes())
    settings_dict = {k: v for k, v in asdict(settings).items() if k != "num_threads"}  # threads don't change results
    h.update(json.dumps(settings_dict, sort_keys=True).encode())
    for text in robot_texts or (ur3e.urdf_text(),):
        h.update(text.encode())
    # the solver itself: its damping and the library that runs it decide the verdicts too
    h.update(f"{IK_REGULARIZATION!r} {importlib.metadata.version('pytorch-kinematics')}".encode())
    return h.hexdigest()  # the entry is named by its first 32 digits and holds all 64


_solvers: dict[tuple[SolverSettings, str], BatchedIK] = {}


def get_solver(settings: SolverSettings, model=None) -> BatchedIK:
    """Solvers are reused per settings and arm (building one draws the seeds and parses the URDF)."""
    model = model or ur3e.model()
    key = (settings, model.content_hash)
    if key not in _solvers:
        _solvers[key] = BatchedIK(settings, model)
    return _solvers[key]


def choose_candidates(owner: np.ndarray, num_globals: int, feasible: np.ndarray, pos_err: np.ndarray,
                      rot_err: np.ndarray, settings: SolverSettings) -> np.ndarray:
    """Index (into the flat candidate arrays) of the chosen candidate of each of ``num_globals``.

    ``owner[N]``: global action of each candidate, non-decreasing (candidates of one global action are
    contiguous, in yaw order). Chosen: the first feasible candidate, else the smallest normalised error
    (the first of equals).
    """
    score = np.where(feasible, 0.0, 1.0 + pos_err / settings.pos_tol + rot_err / settings.rot_tol)
    order = np.lexsort((np.arange(len(owner)), score, owner))  # by owner, then score, then list order
    first = np.ones(len(order), dtype=bool)
    first[1:] = owner[order][1:] != owner[order][:-1]
    chosen = order[first]
    assert len(chosen) == num_globals
    return chosen


def solve_feasibility(
    scene, global_actions, settings: SolverSettings | None = None, use_cache: bool = True
) -> FeasibilityTable:
    """Feasibility of ``global_actions`` (from :func:`kinematics.cell.global_actions.global_actions`) in one solve.

    Every candidate target of every global action is expressed in its robot's base frame; robots
    with the same arm (both UR3e in the bearing cell) share one chain, and all their candidates go
    through one batched solve (one solve per distinct arm); a global action is feasible iff any of
    its candidates is. ``q`` has as many columns as the arm with the most joints (NaN-padded).
    """
    settings = settings or SolverSettings()
    names = tuple(g.name for g in global_actions)
    robots = tuple(g.robot for g in global_actions)
    yaws = [tuple(g.yaw_deg) for g in global_actions]
    counts = np.array([len(y) for y in yaws], dtype=np.int64)
    owner = np.repeat(np.arange(len(names)), counts)
    flat = (np.concatenate([g.candidates_in_base for g in global_actions]) if global_actions
            else np.zeros((0, 4, 4)))
    width = int(counts.max()) if len(counts) else 1
    yaw_table = np.full((len(names), width), np.nan)
    slot = np.arange(len(owner)) - np.repeat(np.cumsum(counts) - counts, counts)  # index within its global
    yaw_table[owner, slot] = np.concatenate([np.asarray(y, dtype=np.float64) for y in yaws]) if yaws else []

    def table(feasible_flat, q_flat, pos_flat, rot_flat, solved_flat, cached):  # candidates -> global actions
        chosen = choose_candidates(owner, len(names), feasible_flat, pos_flat, rot_flat, settings)
        cand_ok = np.zeros((len(names), width), dtype=bool)
        cand_ok[owner, slot] = feasible_flat
        cand_solved = np.zeros((len(names), width), dtype=bool)
        cand_solved[owner, slot] = solved_flat
        return FeasibilityTable(
            names, robots, flat[chosen].reshape(-1, 4, 4), feasible_flat[chosen].astype(bool), q_flat[chosen],
            pos_flat[chosen], rot_flat[chosen], 0.0, cached, settings,
            slot[chosen], yaw_table, cand_ok, cand_solved,
        )

    # the arm of each candidate: one solve per distinct model, in order of first use
    arms: dict[str, object] = {}
    for g in global_actions:
        model = scene.robots[g.robot].model
        arms.setdefault(model.content_hash, model)
    arm_index = {h: i for i, h in enumerate(arms)}
    arm_of = np.repeat(np.array([arm_index[scene.robots[g.robot].model.content_hash] for g in global_actions],
                                dtype=np.int64), counts) if global_actions else np.zeros(0, dtype=np.int64)
    models = list(arms.values())
    dof = max((m.dof for m in models), default=6)
    key = cache_key(scene.content_hash, names, flat, settings, yaws, [m.text for m in models] or None)
    folder = cache_dir() if use_cache else None
    path = folder / f"{key[:32]}.npz" if folder is not None else None
    start = time.perf_counter()
    arrays = _read_cache(path, key) if path is not None else None
    if arrays is not None and all(len(a) == len(flat) for a in arrays):
        out = table(*arrays, True)
        return replace(out, time_s=time.perf_counter() - start)
    solvers = [get_solver(settings, m) for m in models]  # one-time set-up (URDF parse, seeds), not part of T_A
    start = time.perf_counter()
    solve = np.ones(len(flat), dtype=bool)
    if settings.prune_beyond_reach:
        for i, m in enumerate(models):
            mine = arm_of == i
            solve[mine] = (slot[mine] == 0) | ~beyond_reach(flat[mine], settings.pos_tol, m)
    result = IKResult(np.zeros(len(flat), dtype=bool), np.full((len(flat), dof), np.nan),
                      np.full(len(flat), np.inf), np.full(len(flat), np.inf))
    for i, solver in enumerate(solvers):
        rows = solve & (arm_of == i)
        part = solver.solve(flat[rows], owner[rows])
        result.feasible[rows] = part.feasible
        result.q[rows, : solver.model.dof] = part.q
        result.pos_err[rows] = part.pos_err
        result.rot_err[rows] = part.rot_err
    out = table(result.feasible, result.q, result.pos_err, result.rot_err, solve, False)
    out = replace(out, time_s=time.perf_counter() - start)  # T_A: the solve and the choice of candidates
    if path is not None:
        _write_cache(path, key, dict(feasible=result.feasible, q=result.q, pos_err=result.pos_err,
                                     rot_err=result.rot_err, solved=solve, names=np.array(names), owner=owner))
    return out
