"""Writing output files whole or not at all, and checking output paths before any work.

Every file the library or the command line writes goes through :func:`atomic_write_bytes`: the
bytes go to a fresh temporary file in the target's folder, created exclusively and never through a
link (``O_CREAT | O_EXCL | O_NOFOLLOW`` under a random name), are flushed to disk, and the
temporary file is then renamed onto the target. A reader therefore sees the old file or the new
one, never half of one, and a link planted in an output folder is not followed.

Permissions: every output file gets ``0o666`` less the process's umask (``0o644`` under the usual
umask 022), the mode a plain ``open(path, "w")`` would give, whichever command wrote it.
"""

from __future__ import annotations

import os
import secrets
import shutil
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from .problems import UsageError

_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
_FLAGS |= getattr(os, "O_CLOEXEC", 0)


def output_mode() -> int:
    """The mode of every output file: ``0o666`` less the umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _exists_error(path: Path) -> FileExistsError:
    return FileExistsError(f"{path} exists; refusing to overwrite it")


def atomic_write_bytes(path, data: bytes, *, overwrite: bool = True) -> Path:
    """Write ``data`` to ``path`` whole or not at all (see the module's docstring).

    With ``overwrite=False`` an existing ``path`` raises :class:`FileExistsError`, also when the
    name appears while the file is written (the rename is then a hard link, which fails on an
    existing name). The folder must exist. Returns ``path``.
    """
    path = Path(path)
    if not overwrite and os.path.lexists(path):
        raise _exists_error(path)
    for _ in range(16):
        tmp = path.parent / f".{path.name}.{secrets.token_hex(8)}.tmp"
        try:
            fd = os.open(tmp, _FLAGS, output_mode())
            break
        except FileExistsError:
            continue
    else:  # pragma: no cover - sixteen collisions of 64 random bits
        raise FileExistsError(f"cannot create a temporary file next to {path}")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        if overwrite:
            os.replace(tmp, path)
        else:
            try:
                os.link(tmp, path, follow_symlinks=False)
            except FileExistsError:
                raise _exists_error(path) from None
            except OSError:
                # A file system without hard links: the check above is then the guard.
                if os.path.lexists(path):
                    raise _exists_error(path) from None
                os.replace(tmp, path)
    finally:
        if os.path.lexists(tmp):
            os.unlink(tmp)
    return path


def atomic_write_text(path, text: str, *, overwrite: bool = True, newline: str | None = None):
    """:func:`atomic_write_bytes` of ``text`` in UTF-8. ``newline=None`` writes ``text`` as it
    is (``"\\n"`` line ends); another value replaces each ``"\\n"`` with it."""
    if newline not in (None, "", "\n"):
        text = text.replace("\n", newline)
    return atomic_write_bytes(path, text.encode("utf-8"), overwrite=overwrite)


def staged_files(folder, draw: Callable[[Path], Iterable], prefix: str = "gpjax-pump") -> list:
    """Run ``draw(stage)``, which writes files into a hidden staging folder and returns their
    paths, then move them into ``folder`` only once all are written: a failure half-way leaves
    none of them behind, nor a ``folder`` made for them. The stage lies in ``folder``'s nearest
    existing ancestor (itself when it exists), so the moves stay on one file system; ``folder``
    and its missing parents are created only when the files are moved in. Returns the final
    paths (as strings)."""
    folder = Path(folder)
    anchor = folder
    while not anchor.exists():
        anchor = anchor.parent
    stage = Path(tempfile.mkdtemp(prefix=f".{prefix}.", dir=anchor))
    try:
        made = list(draw(stage))
        folder.mkdir(parents=True, exist_ok=True)
        final = []
        for path in made:
            target = folder / Path(path).name
            os.replace(path, target)
            final.append(str(target))
        return final
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _writable_folder(option: str, value: str, folder: Path) -> None:
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {value}: invalid; allowed: a path in a writable folder")


def check_output_file(option: str, value: str) -> Path:
    """A file to write: not a folder, in an existing writable folder; else :class:`UsageError`
    naming ``option``."""
    path = Path(value)
    if path.is_dir():
        raise UsageError(f"{option} {value}: is a folder; allowed: a file path")
    parent = path.parent
    if not parent.is_dir():
        raise UsageError(f"{option} {value}: the folder {parent} does not exist")
    _writable_folder(option, value, parent)
    return path


def check_output_dir(option: str, value: str) -> tuple[Path, Path]:
    """A folder to write into, and its nearest existing ancestor (itself when it exists); a
    path that cannot become a writable folder raises :class:`UsageError` naming ``option``."""
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} {value}: exists and is not a folder; allowed: a folder")
    anchor = path
    while not anchor.exists():
        anchor = anchor.parent
    if not anchor.is_dir():
        raise UsageError(f"{option} {value}: {anchor} is not a folder; allowed: a folder path")
    _writable_folder(option, value, anchor)
    return path, anchor
