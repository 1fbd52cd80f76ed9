"""The error of a bench file that breaks its format, and the collector of its problems.

Every problem names the file, the row (header = row 1, first data row = row 2, as in a
spreadsheet that starts at the header), the column and what is allowed, in one line; the
physical file line is given too, since comment lines come before the header. A loader collects
every problem of a file (up to :data:`MAX_REPORTED_PROBLEMS` listed) and raises them together.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from ..edges import InputError
from ..edges.problems import MAX_REPORTED_PROBLEMS, Problems

__all__ = ["MAX_REPORTED_PROBLEMS", "BenchFileError", "file_problems"]


class BenchFileError(InputError):
    """A bench data file breaks the format; ``str(err)`` lists every problem, one per line.

    Attributes:
        path: the offending file (:class:`~pathlib.Path`, or ``None`` for in-memory text).
        row: 1-based row as a spreadsheet shows it when it starts at the header (header = 1,
            first data row = 2); ``None`` for file-level problems (metadata, missing sidecar...).
        column: column (or metadata / sidecar key) name, or ``None``.
        line: 1-based physical line of the file (differs from ``row`` when comment lines precede
            the header), or ``None``. (It shadows :meth:`InputError.line`; the one-line text of a
            problem is :meth:`one_line`.)
        reason: the problem and what is allowed, without the location.
        problems: every problem found, each a single-problem :class:`BenchFileError`; the
            attributes above are those of the first.
        more: how many further problems were found but not listed.
    """

    def __init__(
        self,
        path: str | os.PathLike | None = None,
        reason: str = "",
        row: int | None = None,
        column: str | None = None,
        *,
        line: int | None = None,
        problems: Sequence[BenchFileError] | None = None,
        more: int = 0,
    ):
        self.path = None if path is None else Path(path)
        self.row = row
        self.column = column
        self.line = line
        super().__init__(reason, problems=problems, more=more)
        self.problems: tuple[BenchFileError, ...] = tuple(self.problems)
        self.args = (str(self),)

    @classmethod
    def collect(cls, problems: Sequence[BenchFileError], more: int = 0) -> BenchFileError:
        """One error holding several problems (the first gives ``path``/``row``/``column``)."""
        first = problems[0]
        return cls(
            first.path,
            first.reason,
            first.row,
            first.column,
            line=first.line,
            problems=problems,
            more=more,
        )

    def _where(self) -> str:
        return "<text>" if self.path is None else str(self.path)

    def location(self) -> str:
        """``FILE: row R (line L), column 'C'`` -- as much of it as is known."""
        parts = []
        if self.row is not None:
            inner = ["header"] if self.row == 1 else []
            if self.line is not None:
                inner.append(f"line {self.line}")
            parts.append(f"row {self.row}" + (f" ({', '.join(inner)})" if inner else ""))
        elif self.line is not None:
            parts.append(f"line {self.line}")
        if self.column is not None:
            parts.append(f"column {self.column!r}")
        return self._where() + (": " + ", ".join(parts) if parts else "")

    def one_line(self) -> str:
        """This problem alone: ``FILE: row R (line L), column 'C': reason``."""
        return f"{self.location()}: {self.reason}"

    def more_line(self) -> str:
        return (
            f"{self._where()}: ... and {self.more} more problem(s) not listed; "
            "fix the ones above and load again"
        )

    def __reduce__(self):
        return (
            _rebuild_error,
            (
                self.path,
                self.reason,
                self.row,
                self.column,
                self.line,
                self.problems if len(self.problems) > 1 else None,
                self.more,
            ),
        )


def _rebuild_error(path, reason, row, column, line, problems, more):
    return BenchFileError(path, reason, row, column, line=line, problems=problems, more=more)


_SAME = object()


def _file_order(p: BenchFileError) -> int:
    # File-level problems first, then by physical line.
    return p.line if p.line is not None else 0


def file_problems(path: Path | None) -> Problems:
    """The collector of one file's problems: ``add(reason, row, column, line, path=...)``
    records a :class:`BenchFileError` in ``path`` (or in the ``path`` given, a sidecar);
    ``raise_if_any()`` raises them together in file order."""

    def make(reason, row=None, column=None, line=None, path=_SAME):
        return BenchFileError(this if path is _SAME else path, reason, row, column, line=line)

    this = path
    return Problems(make, BenchFileError.collect, sort_key=_file_order)
