"""The task a sub-command works on: ``DOMAIN PROBLEM`` or ``--bearings B``, read and grounded.

Shared by the sub-commands of :mod:`jaxpne.cli` and :mod:`jaxpne.plan_cli`; nothing heavy is imported
at module level, so ``--help`` and a bad path stay fast (docs/performance.md).
"""

from __future__ import annotations

import sys
import threading
import time

from jaxpne import cli_args
from jaxpne.errors import PlanningInputError
from jaxpne.inputs import check_single_stdin, read_input_text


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
    from jaxpne import task_cache
    from jaxpne.bearing import bearing_task

    files = [f for f in (args.domain, args.problem) if f is not None]
    if args.bearings is not None:
        if files:
            raise PlanningInputError(f"give DOMAIN PROBLEM or --bearings {args.bearings}, not both "
                                     f"(got {' '.join(files)} and --bearings)", "--bearings")
        if scene is not None:
            cli_args.check_bearings(args.bearings, scene)
        return bearing_task(args.bearings)
    if len(files) < 2:
        raise PlanningInputError("give DOMAIN PROBLEM (two PDDL files), or --bearings B for the built-in "
                                 "bearing task" + (f"; got only {files[0]}" if files else ""), "task")
    check_single_stdin(files, ("DOMAIN", "PROBLEM"))
    with Progress("reading and grounding") as progress:
        task, _ = task_cache.load_task(args.domain, args.problem, args.max_ground_actions, progress)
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


def add_task_args(p, bearings_type=cli_args.bearings):
    """``DOMAIN PROBLEM`` or ``--bearings B``, and the grounding bound."""
    p.add_argument("domain", nargs="?", help="PDDL domain file ('-': standard input)")
    p.add_argument("problem", nargs="?", help="PDDL problem file ('-': standard input)")
    p.add_argument("--bearings", type=bearings_type, metavar="B", help="the built-in bearing task with B bearings")
    p.add_argument("--max-ground-actions", type=cli_args.ground_actions, default=2_000_000, metavar="N",
                   help="refuse a task whose grounding by relaxed reachability reaches more actions "
                        "(default 2000000)")
