"""numba's on-disk cache, made safe: one cache directory per version of the compiled core.

numba keys a cached function by its own source file only (a content hash of that file, plus the function's
bytecode and signature). A function that calls a jitted function of another module -- ``coupled_chunk`` calls
``run_chunk``, the contact kernel and the bump stops, whose machine code is linked into its own -- is therefore
loaded from the cache after an edit of those modules, and silently runs the old code. Here the cache directory
itself is keyed: ``<base>/<key>`` with ``key`` a hash of every source file of ``tbcstudy.core`` and of the
Python, numpy, numba and llvmlite versions (and the ``NUMBA_*`` settings that change code generation), so any
edit anywhere in the core gives an empty directory and nothing compiled from other sources can be loaded.

It must act before the first ``@njit(cache=...)`` decorator runs, because numba picks a function's cache
location when the decorator is applied (``numba.core.caching.UserProvidedCacheLocator`` reads
``numba.config.CACHE_DIR`` then). ``tbcstudy/core/__init__.py`` imports this module first, so every
``tbcstudy.core.*`` import passes here before any kernel module is executed.

Base directory: ``$TBCSTUDY_JIT_CACHE_DIR``, else a ``NUMBA_CACHE_DIR`` the user set (our keyed directories
go inside it), else ``$XDG_CACHE_HOME/tbcstudy/numba`` (``~/.cache/tbcstudy/numba``); if none of these can be
written, a directory under the system's temporary directory (so that numba never falls back to writing
``__pycache__`` next to the sources, where the staleness above would return). ``TBCSTUDY_JIT_CACHE=0`` turns
the cache off for the functions that ask :data:`CACHE` (numba's leaf kernels still cache, in the keyed
directory, which is safe).

Pruning: each use touches ``<key>/last_used``; keyed directories other than the current one that have not been
used for :data:`PRUNE_AFTER_S` are removed, the most recent :data:`KEEP` always kept (several worktrees or
installed versions may share the base). A directory removed under a running process is harmless: numba
re-creates its directory before saving, and a missing index only means a compilation.

The environment variable ``NUMBA_CACHE_DIR`` is set to the keyed directory as well (numba's config re-reads
the environment before compiling, and child processes -- dask workers -- inherit it and arrive at the same
directory, since they compute the same key).
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import shutil
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path

__all__ = ["CACHE", "CACHE_DIR", "CACHE_KEY", "KEEP", "PRUNE_AFTER_S", "source_key", "cache_base", "static",
           "disk_memo", "library_key", "pin_blas_threads", "BLAS_THREAD_ENV",
           "tolerate_unloadable_cache_index"]

KEEP = 4                      # keyed directories always kept (the current one and the most recently used)
PRUNE_AFTER_S = 3 * 86400.0   # others go when unused for three days
_CORE = Path(__file__).resolve().parent
_MARK = "last_used"
_OFF = ("0", "false", "no", "off")
# NUMBA_* variables that do not change the compiled code (so they do not split the cache)
_NEUTRAL_NUMBA_ENV = {"NUMBA_CACHE_DIR", "NUMBA_NUM_THREADS", "NUMBA_DISABLE_PERFORMANCE_WARNINGS",
                      "NUMBA_DEBUG_CACHE", "NUMBA_COLOR_SCHEME", "NUMBA_CAPTURED_ERRORS"}


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "absent"


def source_key(root: Path = _CORE) -> str:
    """A 16-hex-digit hash of every ``*.py`` file under ``root`` (relative path and bytes), the interpreter and
    the numeric stack's versions, and the code-generating ``NUMBA_*`` settings."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    h.update(f"{sys.implementation.cache_tag} {sys.version}".encode())
    for dist in ("numpy", "numba", "llvmlite"):
        h.update(f"{dist}={_version(dist)};".encode())
    for name in sorted(os.environ):
        if name.startswith("NUMBA_") and name not in _NEUTRAL_NUMBA_ENV:
            h.update(f"{name}={os.environ[name]};".encode())
    return h.hexdigest()[:16]


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
        return True
    except OSError:
        return False


def cache_base() -> Path:
    """The directory holding the keyed cache directories (module docstring)."""
    explicit = os.environ.get("TBCSTUDY_JIT_CACHE_DIR")
    if explicit:
        return Path(explicit).expanduser()
    numba_dir = os.environ.get("NUMBA_CACHE_DIR")
    if numba_dir:
        p = Path(numba_dir).expanduser()
        # inherited from a parent that ran this module: the parent of our keyed directory is the base
        return p.parent if (p / _MARK).exists() else p
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "tbcstudy" / "numba"


def _prune(base: Path, current: Path) -> None:
    try:
        entries = [p for p in base.iterdir() if p.is_dir() and p != current and len(p.name) == 16]
    except OSError:
        return

    def last_used(p: Path) -> float:
        try:
            return (p / _MARK).stat().st_mtime
        except OSError:
            try:
                return p.stat().st_mtime
            except OSError:
                return 0.0

    now = time.time()
    for p in sorted(entries, key=last_used, reverse=True)[KEEP - 1:]:
        if now - last_used(p) > PRUNE_AFTER_S:
            shutil.rmtree(p, ignore_errors=True)


def _configure() -> tuple[bool, Path, str]:
    key = source_key()
    base = cache_base()
    if not _writable(base / key):
        base = Path(tempfile.gettempdir()) / f"tbcstudy-numba-{os.getuid() if hasattr(os, 'getuid') else 0}"
        if not _writable(base / key):
            return False, base / key, key
    current = base / key
    try:
        (current / _MARK).touch()
    except OSError:
        pass
    _prune(base, current)
    os.environ["NUMBA_CACHE_DIR"] = str(current)
    if "numba" in sys.modules:   # numba reads the environment at import; once imported, its config object
        from numba.core import config

        config.CACHE_DIR = str(current)
    enabled = os.environ.get("TBCSTUDY_JIT_CACHE", "1").strip().lower() not in _OFF
    return enabled, current, key


#: whether the functions that link code of other modules (``integrate.coupled``) cache on disk
CACHE: bool
#: the keyed directory numba caches in, and its key
CACHE_DIR: Path
CACHE_KEY: str
CACHE, CACHE_DIR, CACHE_KEY = _configure()


# ------------------------------------------------------------------------------------- static function values
def static(dispatcher):
    """``dispatcher`` (an ``@njit`` function) as a value that jitted code can pass to another jitted function
    (a callback argument, as ``kernels.run_chunk``'s ``force`` and ``record``) without making the caller
    uncachable.

    numba lowers a dispatcher used as a value (``run_chunk(..., coupled_force, ...)`` inside a jitted function)
    to its address in this process (``numba.experimental.function_type.lower_constant_dispatcher``), which marks
    the caller's library as holding dynamic globals: numba then refuses to cache it ("Cannot cache compiled
    function ... as it uses dynamic globals"). The callee never reads that address -- a call through a
    ``types.Dispatcher`` argument is resolved at compile time to a direct call of the compiled overload -- so
    the value returned here has a type that behaves as ``types.Dispatcher`` in every respect (typing, calls,
    linking) except that its constant is a null pointer. Use it as a module-level global of the jitted caller::

        _FORCE = static(coupled_force)

        @njit(cache=True)
        def coupled_chunk(...):
            return run_chunk(..., _FORCE, fargs, ...)

    The value is for passing between jitted functions only; calling it from Python calls the dispatcher.
    """
    return _extension()(dispatcher)


@functools.cache
def _extension():
    from numba.core import types
    from numba.core.datamodel import models, register_default
    from numba.core.imputils import lower_constant
    from numba.core.typing.typeof import typeof_impl

    class StaticDispatcherType(types.Dispatcher):
        """types.Dispatcher whose constant carries no process address (see ``static``)."""

        def __init__(self, dispatcher):
            self._store_object(dispatcher)
            fn = dispatcher.py_func
            # the name enters mangled symbol names: the function's qualified name, stable across processes
            super(types.Dispatcher, self).__init__(f"static({fn.__module__}.{fn.__qualname__})")

    class StaticFunction:
        __slots__ = ("dispatcher",)

        def __init__(self, dispatcher):
            if not hasattr(dispatcher, "py_func") or not hasattr(dispatcher, "get_call_template"):
                raise TypeError(f"static() takes a numba @njit function, not {type(dispatcher).__name__}")
            self.dispatcher = dispatcher

        def __call__(self, *args, **kwargs):
            return self.dispatcher(*args, **kwargs)

        def __repr__(self):
            return f"static({self.dispatcher.py_func.__qualname__})"

    @typeof_impl.register(StaticFunction)
    def _typeof_static(val, c):
        return StaticDispatcherType(val.dispatcher)

    register_default(StaticDispatcherType)(models.OpaqueModel)

    @lower_constant(StaticDispatcherType)
    def _lower_static(context, builder, ty, pyval):
        return context.get_constant_null(ty)

    return StaticFunction


# ------------------------------------------------------------------------------------------ results on disk
_PARAMS = _CORE.parent / "params"
_MEMO_SLOTS = 2              # per function: in-process results kept (a study's runs share one structure)


@functools.cache
def library_key() -> str:
    """A hash of the parameter library's files (``tbcstudy/params``): a result computed from library entries
    is stale when they change."""
    h = hashlib.sha256()
    for path in sorted(_PARAMS.rglob("*.toml")):
        h.update(path.relative_to(_PARAMS).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def _freeze(obj, seen=None):
    """Mark every ndarray reachable through dataclass fields, tuples, lists and dicts read-only: a memoised
    result is shared by its callers, so one that wrote into it would change the others' input; this way it
    fails loudly instead."""
    import dataclasses

    import numpy as np

    if isinstance(obj, np.ndarray):
        obj.flags.writeable = False
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            _freeze(getattr(obj, f.name))
    elif isinstance(obj, (tuple, list)):
        for x in obj:
            _freeze(x)
    elif isinstance(obj, dict):
        for x in obj.values():
            _freeze(x)
    return obj


def disk_memo(name: str, key):
    """Decorator: memoise a deterministic, picklable result in memory and on disk, in the keyed cache
    directory (so an edit of the core, which may change the result, starts afresh).

    ``key(*args, **kwargs)`` returns a ``repr``-stable description of everything the result depends on outside
    the core's sources and the parameter library (both are in the file's key already), or None to compute
    without memoising. The result's arrays are made read-only (see ``_freeze``). The file is written to a
    temporary name and renamed, so concurrent processes (dask workers) never read half a file; an unreadable
    file is recomputed. ``TBCSTUDY_JIT_CACHE=0`` or ``TBCSTUDY_DISK_MEMO=0`` keeps the in-memory part only.
    """

    def wrap(fn):
        mem: dict = {}

        @functools.wraps(fn)
        def memoised(*args, **kwargs):
            k = key(*args, **kwargs)
            if k is None:
                return fn(*args, **kwargs)
            text = repr((name, library_key(), k))
            digest = hashlib.sha256(text.encode()).hexdigest()[:24]
            hit = mem.get(digest)
            if hit is not None:
                return hit
            path = CACHE_DIR / "memo" / f"{name}-{digest}.pkl"
            value = None
            on_disk = CACHE and os.environ.get("TBCSTUDY_DISK_MEMO", "1").strip().lower() not in _OFF
            if on_disk:
                try:
                    with open(path, "rb") as fh:
                        stored_text, value = pickle.load(fh)
                    if stored_text != text:      # a hash collision: never return another key's result
                        value = None
                except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError, ValueError):
                    value = None
            if value is None:
                value = fn(*args, **kwargs)
                if on_disk:
                    try:
                        path.parent.mkdir(parents=True, exist_ok=True)
                        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
                        with open(tmp, "wb") as fh:
                            pickle.dump((text, value), fh, protocol=pickle.HIGHEST_PROTOCOL)
                        os.replace(tmp, path)
                    except OSError:
                        pass
            _freeze(value)
            if len(mem) >= _MEMO_SLOTS:
                mem.pop(next(iter(mem)))
            mem[digest] = value
            return value

        memoised.memo_clear = mem.clear
        return memoised

    return wrap


# ----------------------------------------------------------------------------------- foreign cache entries
_INDEX_PATCHED = False


def tolerate_unloadable_cache_index() -> None:
    """Let numba treat a cache index it cannot unpickle as empty (recompile and overwrite it) instead of failing.

    A contact model registered at run time from a module other processes cannot import (a script, a test:
    ``tbcstudy.core.contact.registry``) types the coupled functions with its parameter class, and numba's cache
    index then names that class: every other process's load of the index raised ModuleNotFoundError. Called by
    the plug-in interface when it is imported, before any compiled function runs (numba is loaded by then, so
    ``pin_blas_threads`` keeps working before it)."""
    global _INDEX_PATCHED
    if _INDEX_PATCHED:
        return
    from numba.core import caching

    original = caching.IndexDataCacheFile._load_index

    def _load_index(self):
        try:
            return original(self)
        except (ImportError, AttributeError, pickle.UnpicklingError, EOFError):
            return {}

    caching.IndexDataCacheFile._load_index = _load_index
    _INDEX_PATCHED = True


# ------------------------------------------------------------------------------------------------ threads
#: the variables that set the thread count of the BLAS/LAPACK and OpenMP runtimes numpy and scipy load
BLAS_THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
                   "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")


def pin_blas_threads(n: int = 1) -> bool:
    """Run BLAS/LAPACK (the eigen-solves and dense products of the model build) on ``n`` threads, so that a
    run's bytes do not depend on the machine's core count or on where it runs: a multi-threaded BLAS sums in
    another order and moves the modes, hence every output, by ~1e-10 relative. A ``tbcstudy simulate`` and a
    run inside a study (dask workers start with these variables at 1: ``distributed.nanny.pre-spawn-environ``)
    then give the same bytes.

    The runtimes read the variables when they are loaded, so this must run before numpy is imported; once it
    is, threadpoolctl (if installed) limits the loaded libraries instead. Returns True when the limit is in
    force for this process.
    """
    for name in BLAS_THREAD_ENV:
        os.environ[name] = str(int(n))
    if "numpy" not in sys.modules and "scipy" not in sys.modules:
        return True
    try:
        # optional dependency (not required by the core): limits the runtimes already loaded, when installed
        from threadpoolctl import threadpool_limits
    except ImportError:
        return False
    threadpool_limits(limits=int(n))
    return True
