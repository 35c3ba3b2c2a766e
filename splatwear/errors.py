"""User-facing errors. The CLI prints them as one line and exits with code 2."""

from __future__ import annotations

__all__ = ["SplatwearError", "InputError"]


class SplatwearError(Exception):
    """A problem the user can fix (bad path, malformed file, impossible option)."""


class InputError(SplatwearError, ValueError):
    """A malformed or missing input file; the message names the file and what is wrong."""

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")
