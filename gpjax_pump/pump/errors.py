"""Errors of pump files: one line per problem, each naming its dotted key.

A pump file is user input, so every problem says *which key* is wrong, *what value* it holds and
*what is allowed*, in one line, without a traceback. :class:`PumpFileError` is the pump files'
:class:`~gpjax_pump.edges.InputError`; the command line maps it to exit code 2.
"""

from __future__ import annotations

from ..edges import InputError


class PumpFileError(InputError):
    """A pump file (or a ``--set`` override) that cannot be loaded.

    Attributes:
        key: the dotted key most responsible (``"gears.profile_shift"``), a section name for an
            unknown section, or ``None`` when the problem is not tied to one key (a TOML syntax
            error, a missing file).
        value: the offending value as written (``None`` when the key is missing).
        allowed: what the key accepts, in words (``"a number in [0.5, 500] mm"``).
        source: the file path or pump name the problem was found in (``None`` if unknown).
        reason: the message without the source prefix.
        problems: every problem found, each a :class:`PumpFileError` with its own key; a single
            problem lists itself. ``str(error)`` has one line per problem.
    """

    def __init__(
        self,
        reason: str,
        *,
        key: str | None = None,
        value: object = None,
        allowed: str | None = None,
        source: str | None = None,
        problems: list[PumpFileError] | None = None,
    ):
        self.key = key
        self.value = value
        self.allowed = allowed
        self.source = source
        super().__init__(reason, problems=problems)
        # The message is the rendered text (not the bare reason), as a traceback shows it.
        self.args = (self.render(),)

    def one_line(self) -> str:
        """This problem alone, one line: ``"<source>: <key> = <value>: <reason>; allowed: ..."``."""
        return f"{self.source}: {self.reason}" if self.source else self.reason

    @property
    def keys(self) -> list[str | None]:
        """The keys of all problems, in the order found."""
        return [p.key for p in self.problems]

    def with_source(self, source: str | None) -> PumpFileError:
        """Attach a source to this error and each of its problems (returns ``self``)."""
        if source is None:
            return self
        for p in self.problems:
            if p.source is None:
                p.source = source
        if self.source is None:
            self.source = source
        self.args = (self.render(),)
        return self

    @classmethod
    def collect(cls, problems: list[PumpFileError], source: str | None = None) -> PumpFileError:
        """One error that reports several problems; its own key/value are the first problem's."""
        if not problems:
            raise ValueError("collect() needs at least one problem")
        if len(problems) == 1:
            return problems[0].with_source(source)
        first = problems[0]
        err = cls(
            first.reason,
            key=first.key,
            value=first.value,
            allowed=first.allowed,
            source=source if source is not None else first.source,
            problems=list(problems),
        )
        return err.with_source(source)


def problem(key: str | None, value: object, reason: str, allowed: str | None) -> PumpFileError:
    """A one-line problem ``"<key> = <value>: <reason>; allowed: <allowed>"``."""
    head = f"{key} = {format_value(value)}" if key is not None else format_value(value)
    text = f"{head}: {reason}"
    if allowed:
        text += f"; allowed: {allowed}"
    return PumpFileError(text, key=key, value=value, allowed=allowed)


def format_value(value: object) -> str:
    """A value as it would be written in TOML, short enough for one line."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value) if len(value) <= 60 else repr(value[:57] + "...")
    if isinstance(value, float):
        text = f"{value:.6g}"
        # Keep a float recognisable as one ("12.0", not "12"): int keys reject floats.
        return text if any(c in text for c in ".eni") else text + ".0"
    if isinstance(value, dict):
        return "a table {" + ", ".join(list(value)[:4]) + ("...}" if len(value) > 4 else "}")
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
