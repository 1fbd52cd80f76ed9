"""Compiled functions kept on disk between processes (``jax.export``), for the command line.

Every CLI run is a fresh process. JAX's persistent cache keeps the compiled executable of the
coupled solve, but finding it needs the program first: tracing the solve (its while loops,
custom JVP, Radau steps) and lowering it takes most of a warm run's wait before any point is
solved. :func:`cached_call` exports the function once (``jax.export``: the lowered program,
serialised) under a key that covers everything the program depends on, and a later process
deserialises it instead of tracing, so only the cached executable has to be loaded.

The key hashes the structure and static fields of the arguments, every array's shape, dtype
and sharding (a program sharded over several devices is exported with its shardings), the
source of the whole package and the jax version and backend; any change gives a new entry. It
is a cache only: an entry that cannot be read is rebuilt, a failure to write is ignored, and
arguments inside a transformation (tracers) bypass it.
"""

from __future__ import annotations

import copyreg
import functools
import hashlib
import os
import pickle
from pathlib import Path

import equinox as eqx
import jax

from .cache import store_pickle

__all__ = ["cached_call", "export_key"]

try:  # equinox's "missing" sentinel must unpickle as itself for its modules' tree definitions.
    from equinox._module._flatten import MISSING as _EQX_MISSING

    def _eqx_missing():
        return _EQX_MISSING

    copyreg.pickle(type(_EQX_MISSING), lambda _: (_eqx_missing, ()))
except ImportError:  # another equinox: tree definitions that do not round-trip are not stored
    pass


@functools.lru_cache(maxsize=1)
def _source_digest() -> bytes:
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.digest()


def _split(args):
    dyn, static = eqx.partition(args, eqx.is_array)
    leaves, treedef = jax.tree_util.tree_flatten(dyn)
    return leaves, treedef, static


def export_key(name: str, args) -> str:
    """A hex digest of everything the program of ``name`` applied to ``args`` depends on."""
    return _key(name, *_split(args))


def _key(name, leaves, treedef, static) -> str:
    from ._version import __version__

    h = hashlib.sha256()
    h.update(name.encode())
    h.update(str(treedef).encode())
    h.update(eqx.tree_pformat(static, short_arrays=True).encode())
    for x in leaves:
        h.update(f"{x.dtype}{x.shape}{_sharding_tag(x)};".encode())
    h.update(_source_digest())
    backend = jax.default_backend()
    h.update(f"jax {jax.__version__} {backend} gpjax_pump {__version__}".encode())
    return h.hexdigest()


def _sharding(x):
    """A leaf's sharding where it spans several devices (a sharded program's argument), else
    None: a single-device program is exported without one and runs on whichever device its
    arguments are on."""
    s = getattr(x, "sharding", None)
    return s if s is not None and len(s.device_set) > 1 else None


def _sharding_tag(x) -> str:
    s = _sharding(x)
    if s is None:
        return ""
    spec = getattr(s, "spec", None)
    return f"@{len(s.device_set)}:{spec}"


_MEMO: dict[str, object] = {}


def _load(path: Path):
    with open(path, "rb") as fh:
        blob, out_tree = pickle.load(fh)
    return jax.export.deserialize(blob), out_tree


def _store(path: Path, exp, out_tree) -> None:
    try:
        # Only a tree definition that comes back as itself is kept.
        if str(pickle.loads(pickle.dumps(out_tree))) != str(out_tree):
            return
        blob = exp.serialize()
    except Exception:  # e.g. serialisation unavailable: keep the program in memory only
        return
    store_pickle(path, (blob, out_tree))


def cached_call(fn, name: str, args, folder: str | os.PathLike | None):
    """``fn(*args)``, through an exported program kept in ``folder`` (None: a plain jitted
    call). ``fn`` must be a pure function of ``args`` whose output is a pytree of arrays;
    ``name`` tells its programs apart. Returns (output, whether the program came from disk)."""
    leaves, treedef, static = _split(args)
    if folder is None or any(isinstance(x, jax.core.Tracer) for x in leaves):
        return eqx.filter_jit(fn)(*args), False

    traced = {}

    def flat(*xs):
        out = fn(*eqx.combine(jax.tree_util.tree_unflatten(treedef, xs), static))
        out_leaves, traced["tree"] = jax.tree_util.tree_flatten(out)
        return out_leaves

    key = _key(name, leaves, treedef, static)
    path = Path(folder) / f"{name}-{key[:32]}.jaxexport"
    loaded = False
    entry = _MEMO.get(key)
    if entry is None:
        try:
            entry = _load(path)
            loaded = True
        except Exception:  # absent, truncated or from another version: export it here
            exp = jax.export.export(jax.jit(flat))(
                *[jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=_sharding(x)) for x in leaves]
            )
            out_tree = traced["tree"]
            _store(path, exp, out_tree)
            entry = (exp, out_tree)
        entry = (jax.jit(entry[0].call), entry[1])
        _MEMO[key] = entry
    call, out_tree = entry
    return jax.tree_util.tree_unflatten(out_tree, call(*leaves)), loaded
