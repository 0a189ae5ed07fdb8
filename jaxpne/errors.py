"""Errors that reach the user, and the exit codes the CLI maps them to.

Every error names where the problem is (file, line/column where known, the object or action) and
what is unsupported or wrong, so a user can fix the input without reading jaxpne's code.
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_BAD_INPUT = 2  # malformed or unsupported PDDL / plan file, bad arguments
EXIT_NO_PLAN = 3  # the search ended without a plan (node limit, exhausted, unreachable goal)
EXIT_INVALID_PLAN = 4  # `jaxpne validate`: the plan does not solve the task


class JaxpneError(Exception):
    """Base class of the errors jaxpne reports to users."""

    exit_code = 1


class PlanningInputError(JaxpneError):
    """Bad input: a syntax error, an unsupported construct, an undeclared name, ..."""

    exit_code = EXIT_BAD_INPUT

    def __init__(self, message: str, file: str | None = None, line: int | None = None,
                 column: int | None = None):
        self.file, self.line, self.column, self.detail = file, line, column, message
        where = file or "<input>"
        if line is not None:
            where += f":{line}"
            if column is not None:
                where += f":{column}"
        super().__init__(f"{where}: {message}")


class UnsolvableError(JaxpneError):
    """The task has no plan (proved, e.g. a goal atom is not even relaxed-reachable)."""

    exit_code = EXIT_NO_PLAN
