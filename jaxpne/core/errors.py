"""Errors that reach the user, and the exit codes the CLI maps them to.

One contract: every error a user can cause (a bad file, bad bytes, a bad number, a bad path, a task
too large for this machine) is a :class:`PlanningInputError` that names where the problem is (file,
line/column where known, the parameter, the object or action) and what is wrong, and exits with
code 2. Library errors (``OSError``, ``UnicodeDecodeError``, ``ValueError`` of the scene loader, ...)
are converted where they arise, at the boundary that knows the file or parameter (:mod:`jaxpne.core.inputs`,
the scene loader, the argument checks), never by a catch-all. Anything else that escapes is a bug:
the CLI reports it as an :class:`InternalError` (exit code 70) and says so.
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_BAD_INPUT = 2  # malformed or unsupported PDDL / plan / scene file, bad arguments, bad paths
EXIT_NO_PLAN = 3  # the search ended without a plan (node limit, exhausted, unreachable goal)
EXIT_INVALID_PLAN = 4  # `jaxpne validate`: the plan does not solve the task
EXIT_INTERNAL = 70  # a bug in jaxpne (BSD sysexits EX_SOFTWARE)
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT)

QUOTE_LIMIT = 120  # characters of a user's input that a message quotes (a plan line, a name)
MESSAGE_LIMIT = 2000  # characters of a whole message: what any quoted input is cut to at the latest


def shorten(text: str, limit: int = QUOTE_LIMIT) -> str:
    """``text`` if it has at most ``limit`` characters, else its head and tail around a note of how
    many characters were left out: a message names the input, it does not echo a 200 KB line."""
    if len(text) <= limit:
        return text
    keep = max(limit - 40, 20)
    head, tail = text[: keep * 2 // 3], text[len(text) - keep // 3:]
    return f"{head} … [{len(text) - len(head) - len(tail):,} characters left out] … {tail}"


def quote(text: str) -> str:
    """A user's input in a message: quoted, and shortened (:func:`shorten`)."""
    return repr(shorten(text))


class JaxpneError(Exception):
    """Base class of the errors jaxpne reports to users. Its message is cut to ``MESSAGE_LIMIT``
    characters (:func:`shorten`), whatever input it quotes."""

    exit_code = 1

    def __init__(self, message: str = "", *args):
        super().__init__(shorten(str(message), MESSAGE_LIMIT), *args)


class PlanningInputError(JaxpneError):
    """Bad input: a syntax error, an unsupported construct, an undeclared name, a bad number or path.

    ``file`` is the file or the command-line parameter (``--beta``) the problem is in.
    """

    exit_code = EXIT_BAD_INPUT

    def __init__(self, message: str, file: str | None = None, line: int | None = None,
                 column: int | None = None):
        message = shorten(message, MESSAGE_LIMIT)
        self.file, self.line, self.column, self.detail = file, line, column, message
        where = file or "<input>"
        if line is not None:
            where += f":{line}"
            if column is not None:
                where += f":{column}"
        super().__init__(f"{where}: {message}")


class InvalidValueError(PlanningInputError, ValueError):
    """A bad value (a number out of range, a malformed scene entry). Also a ``ValueError``, so library
    callers that catch ``ValueError`` keep working; the CLI reports it like any bad input."""


class UnsolvableError(JaxpneError):
    """The task has no plan (proved, e.g. a goal atom is not even relaxed-reachable)."""

    exit_code = EXIT_NO_PLAN


class InternalError(JaxpneError):
    """A bug in jaxpne (a broken invariant, e.g. the search returned an invalid plan), not a user error."""

    exit_code = EXIT_INTERNAL

    def __init__(self, message: str):
        super().__init__(f"internal error (a bug in jaxpne, please report it with the command line): {message}")
