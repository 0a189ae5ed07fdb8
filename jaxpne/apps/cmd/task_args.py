"""The task a sub-command works on: ``DOMAIN PROBLEM`` or ``--bearings B``, read and grounded.

Shared by the sub-commands of :mod:`jaxpne.cli` and :mod:`jaxpne.apps.cmd.plan_cmd`; nothing heavy is imported
at module level, so ``--help`` and a bad path stay fast (docs/performance.md).
"""

from __future__ import annotations

import sys
import threading
import time

from jaxpne.apps.cmd import arg_types
from jaxpne.core.errors import PlanningInputError
from jaxpne.core.inputs import check_single_stdin, read_input_text


class Progress:
    """Progress lines on stderr for long steps: silent for the first ``after_s`` seconds, then at
    most one line per ``every_s``.

    Called with a message as each phase starts or advances. Used as a context manager it also
    repeats the latest message, with the time, while one call runs past ``every_s`` (a parse of a
    large file is one call into the parser), and stops when the block ends, so a fast run prints
    nothing and the search after it is never interleaved with these lines.
    """

    def __init__(self, what: str, after_s: float = 2.0, every_s: float = 2.0):
        self.what, self.after_s, self.every_s = what, after_s, every_s
        self.start = self.last = time.monotonic()
        self.message: str | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def __call__(self, message: str) -> None:
        with self._lock:
            self.message = message
            self._print_if_due()

    def _print_if_due(self) -> None:
        now = time.monotonic()
        if self.message is not None and now - self.start >= self.after_s and now - self.last >= self.every_s:
            print(f"jaxpne: {self.what} ({now - self.start:.0f} s): {self.message}", file=sys.stderr, flush=True)
            self.last = now

    def _repeat(self) -> None:
        while not self._stop.wait(0.25):
            with self._lock:
                self._print_if_due()

    def __enter__(self):
        self._thread = threading.Thread(target=self._repeat, name="jaxpne-progress", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        return False


def task_from_args(args, scene=None):
    """The task named on the command line: ``DOMAIN PROBLEM`` or ``--bearings B`` (exactly one)."""
    from jaxpne.pddl import task_cache
    from jaxpne.problems.bearing import DEFAULT_READING, bearing_task, reading_capacity_one

    files = [f for f in (args.domain, args.problem) if f is not None]
    if args.bearings is not None:
        if files:
            raise PlanningInputError(f"give DOMAIN PROBLEM or --bearings {args.bearings}, not both "
                                     f"(got {' '.join(files)} and --bearings)", "--bearings")
        if scene is not None:
            arg_types.check_bearings(args.bearings, scene)
        return bearing_task(args.bearings,
                            hi_capacity_one=reading_capacity_one(getattr(args, "reading", None) or DEFAULT_READING))
    if len(files) < 2:
        raise PlanningInputError("give DOMAIN PROBLEM (two PDDL files), or --bearings B for the built-in "
                                 "bearing task" + (f"; got only {files[0]}" if files else ""), "task")
    check_single_stdin(files, ("DOMAIN", "PROBLEM"))
    with Progress("reading and grounding") as progress:
        task, _ = task_cache.cached_task(args.domain, args.problem, args.max_ground_actions, progress)
    for note in task.notes:
        print(f"jaxpne: note: {note}", file=sys.stderr)
    return task


def check_task_files(args) -> None:
    """Refuse an unreadable DOMAIN / PROBLEM (missing, a folder, not UTF-8) before the planner's
    imports (NumPy, the PDDL parser, kinematics): a mistyped path exits 2 at once. Standard input is
    left to the parse, which reads it once."""
    if args.bearings is not None:
        return
    for path, kind in ((args.domain, "domain"), (args.problem, "problem")):
        if path is not None and str(path) != "-":
            read_input_text(path, f"PDDL {kind} file")


def add_task_args(p, bearings_type=arg_types.bearings):
    """``DOMAIN PROBLEM`` or ``--bearings B``, and the grounding bound."""
    p.add_argument("domain", nargs="?", help="PDDL domain file ('-': standard input)")
    p.add_argument("problem", nargs="?", help="PDDL problem file ('-': standard input)")
    p.add_argument("--bearings", type=bearings_type, metavar="B", help="the built-in bearing task with B bearings")
    add_reading_arg(p)
    p.add_argument("--max-ground-actions", type=arg_types.ground_actions, default=2_000_000, metavar="N",
                   help="refuse a task whose grounding by relaxed reachability reaches more actions "
                        "(default 2000000)")


def add_reading_arg(p, further: tuple[str, ...] = ()) -> None:
    """``--reading`` of the built-in bearing task (``jaxpne.problems.bearing.READINGS``); ``further``:
    the further readings of ``jaxpne.problems.domains.readings`` a command also offers."""
    from jaxpne.problems.bearing import DEFAULT_READING, READINGS

    more = f"; also the further readings {', '.join(further)}, planned without action reduction" if further else ""
    p.add_argument("--reading", choices=tuple(READINGS) + further, default=DEFAULT_READING,
                   help="with --bearings: cell (default): what the cell holds at once, one bearing on the "
                        "inspection place; paper: the paper's reading behind Table I, any number there"
                        f"{more} (docs/bearing-domain.md)")
