"""JAX's persistent compilation cache for the command line (and anyone who wants it).

Compiling the periodic steady-state solve takes far longer than running it; with the cache a
second CLI run of the same job loads the compiled executables from disk instead. The cache is a
process-wide JAX setting, so the library never turns it on by itself: the CLI calls
:func:`enable_compilation_cache` before any JAX work.
"""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import jax

__all__ = ["cache_dir", "enable_compilation_cache", "cache_disabled_by_env", "store_pickle"]


def cache_disabled_by_env() -> bool:
    """True when ``GPJAX_PUMP_NO_CACHE`` is set to something other than ``""``/``0``."""
    return os.environ.get("GPJAX_PUMP_NO_CACHE", "").strip() not in ("", "0")


def cache_dir() -> Path:
    """``$GPJAX_PUMP_CACHE_DIR``, else ``$XDG_CACHE_HOME/gpjax_pump/jax``, else ``~/.cache/...``."""
    explicit = os.environ.get("GPJAX_PUMP_CACHE_DIR")
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "gpjax_pump" / "jax"


def enable_compilation_cache(path: str | os.PathLike | None = None) -> Path | None:
    """Turn on JAX's persistent compilation cache; return its folder, or None if disabled.

    Disabled (returns None, changes nothing) when ``GPJAX_PUMP_NO_CACHE=1``. Every compiled
    program is cached, however small or quick to compile: ``min_compile_time_secs = 0``, and a
    minimum entry size of -1, which in jax 0.10 means "no size limit, and do not let JAX raise
    it for the file system" (0 would let it). A folder that cannot be created disables the
    cache rather than failing the command.
    """
    if cache_disabled_by_env():
        return None
    folder = Path(path) if path is not None else cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    jax.config.update("jax_compilation_cache_dir", os.fspath(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
    return folder


def store_pickle(path: str | os.PathLike, obj) -> None:
    """Pickle ``obj`` to ``path`` whole or not at all (a temporary file beside it, renamed into
    place), for the caches beside the compilation cache: a failure to write is ignored."""
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.parent / f".{path.name}.{os.getpid()}.tmp"
        with open(tmp, "wb") as fh:
            pickle.dump(obj, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except Exception:
        pass
    finally:
        if tmp is not None and tmp.exists():
            tmp.unlink()
