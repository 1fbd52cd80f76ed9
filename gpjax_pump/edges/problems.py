"""The one error type of bad input, and the "did you mean" hints it carries.

A problem says *where* it was found (a file, and in it a row, a line, a column or a dotted key),
*what* is wrong and *what is allowed*, in one line. :class:`InputError` holds one problem or
several, found together so that a user fixes them in one round; ``str(err)`` has one line a
problem. The pump-file, bench-file and command-line errors are subclasses that differ only in how
a line reads; the command line maps every :class:`InputError` to exit code 2.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence

MAX_REPORTED_PROBLEMS = 30
"""At most this many problems are listed in one message; the rest are counted."""

MAX_COLLECTED = 1000
"""A checker stops scanning a (huge) broken input after this many problems."""


class InputError(ValueError):
    """Bad input, found before any work starts: one or several problems.

    Attributes:
        reason: what is wrong and what is allowed, without the location.
        problems: every problem, each an error of the same class; a single problem lists itself.
            The other attributes of a collection are those of its first problem.
        more: how many further problems were found but not listed.

    Subclasses add their location fields (a key, a file and row, ...) and override
    :meth:`one_line`, the one-line form of a single problem, and where the closing line of an
    error with unlisted problems differs, :meth:`more_line`. :meth:`line` is the same text under
    the name the pump-file errors have always had; a subclass whose location includes a
    physical line number (the bench files' ``line`` attribute) shadows it, so code that handles
    any :class:`InputError` calls :meth:`one_line`.
    """

    def __init__(
        self, reason: str = "", *, problems: Sequence[InputError] | None = None, more: int = 0
    ):
        self.reason = reason
        self.problems = list(problems) if problems else [self]
        self.more = more
        super().__init__(reason)

    def one_line(self) -> str:
        """This problem alone, in one line."""
        return self.reason

    def line(self) -> str:
        """The same as :meth:`one_line`."""
        return self.one_line()

    def more_line(self) -> str:
        """The closing line when :attr:`more` problems were found but not listed."""
        return f"... and {self.more} more problem(s) not listed; fix the ones above and try again"

    def render(self) -> str:
        if len(self.problems) > 1:
            lines = [p.one_line() for p in self.problems]
        else:
            lines = [self.one_line()]
        if self.more:
            lines.append(self.more_line())
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.render()


class UsageError(InputError):
    """A command-line value that makes no sense (exit code 2, one line, no traceback)."""


class Problems:
    """Collects the problems of one input while it is checked; :meth:`raise_if_any` raises them
    together as one error, in the order given by ``sort_key``, at most
    :data:`MAX_REPORTED_PROBLEMS` of them listed.

    ``make(*args, **kwargs)`` builds one problem (an :class:`InputError`) from what :meth:`add`
    is given, so each input names its locations its own way; ``collect(problems, more=n)`` builds
    the error that holds the listed ones (e.g. a subclass's ``collect`` classmethod).
    """

    def __init__(self, make, collect, sort_key=None):
        self._make = make
        self._collect = collect
        self._sort_key = sort_key
        self.items: list[InputError] = []

    def add(self, *args, **kwargs) -> None:
        self.items.append(self._make(*args, **kwargs))

    def full(self) -> bool:
        return len(self.items) >= MAX_COLLECTED

    def __bool__(self) -> bool:
        return bool(self.items)

    def raise_if_any(self) -> None:
        if self.items:
            items = sorted(self.items, key=self._sort_key) if self._sort_key else self.items
            shown = items[:MAX_REPORTED_PROBLEMS]
            raise self._collect(shown, more=len(self.items) - len(shown))


def suggest(
    name: str,
    candidates: Iterable[str],
    *,
    n: int = 1,
    cutoff: float = 0.6,
    ignore_case: bool = False,
    leaf_cutoff: float | None = None,
) -> list[str]:
    """The candidates closest to ``name`` (at most ``n``; empty when none is close).

    ``ignore_case`` tries again in lower case when the exact spelling finds nothing;
    ``leaf_cutoff`` tries the last dotted part alone (a key in the wrong section,
    ``gears.tip_clearance_mm`` for ``housing.tip_clearance_mm``).
    """
    candidates = list(candidates)
    hits = difflib.get_close_matches(name, candidates, n=n, cutoff=cutoff)
    if not hits and ignore_case:
        by_lower = {c.lower(): c for c in candidates}
        hits = [by_lower[c] for c in difflib.get_close_matches(name.lower(), by_lower, n, cutoff)]
    if not hits and leaf_cutoff is not None:
        leaves = {c.rsplit(".", 1)[-1]: c for c in candidates}
        leaf = name.rsplit(".", 1)[-1]
        hits = [leaves[h] for h in difflib.get_close_matches(leaf, leaves, n, leaf_cutoff)]
    return hits


def did_you_mean(name: str, candidates: Iterable[str], *, quote: bool = True, **kw) -> str:
    """``"; did you mean 'x'?"`` for the closest candidate, or ``""`` (see :func:`suggest`)."""
    hits = suggest(name, candidates, **kw)
    if not hits:
        return ""
    return f"; did you mean {hits[0]!r}?" if quote else f"; did you mean {hits[0]}?"
