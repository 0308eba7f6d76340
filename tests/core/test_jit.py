"""The numba cache policy (tbcstudy.core.jit): a cache directory per version of the core's sources, callbacks
that keep a caller cachable, results memoised on disk, old directories pruned, BLAS threads pinned."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _python(code: str, cache_base: Path, extra_path: Path | None = None, env: dict | None = None) -> dict:
    """Run ``code`` in a fresh interpreter with the cache base at ``cache_base``; it prints one JSON line."""
    e = dict(os.environ, TBCSTUDY_JIT_CACHE_DIR=str(cache_base), **(env or {}))
    e.pop("NUMBA_CACHE_DIR", None)
    e["PYTHONPATH"] = os.pathsep.join(str(p) for p in (ROOT, extra_path) if p is not None)
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=e, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_cache_key_changes_when_any_core_source_changes_and_only_then(tmp_path):
    from tbcstudy.core.jit import source_key

    (tmp_path / "sub").mkdir()
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    k0 = source_key(tmp_path)
    assert source_key(tmp_path) == k0
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")      # a module the cached function only calls
    k1 = source_key(tmp_path)
    assert k1 != k0
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    assert source_key(tmp_path) == k0                     # back to the same sources: the same directory
    (tmp_path / "c.py").write_text("")                    # a new module changes it too
    assert source_key(tmp_path) != k0


def test_every_core_kernel_caches_in_the_keyed_directory_not_beside_the_sources(tmp_path):
    r = _python("""
        import json
        import numba
        from tbcstudy.core import jit
        from tbcstudy.core.integrate import coupled, kernels, stops
        paths = [f._cache._cache_path for f in (coupled.coupled_chunk, coupled.coupled_force, stops.bump_stop_forces,
                                                kernels.csr_matvec)]
        print(json.dumps({"dir": str(jit.CACHE_DIR), "key": jit.CACHE_KEY, "numba": numba.config.CACHE_DIR,
                          "paths": paths, "cache": jit.CACHE, "chunk_cached": coupled._CACHE}))
    """, tmp_path)
    assert Path(r["dir"]).parent == tmp_path and Path(r["dir"]).name == r["key"]
    assert r["numba"] == r["dir"]
    assert all(p.startswith(r["dir"]) for p in r["paths"]), r["paths"]
    assert r["cache"] and r["chunk_cached"]


_CALLBACK_MODULE = """
from numba import njit
from tbcstudy.core.jit import static


@njit(cache=False)
def loop(n, f, x):                       # a generic loop taking its callback as an argument (like run_chunk),
    s = 0.0                              # too large for LLVM to inline (inlined, the callback value is dead code)
    for i in range(n):
        s += f(x, i)
        if s > 1e9:
            s = s * 0.50 - f(x, 0)
        if s > 2e9:
            s = s * 0.51 - f(x, 1)
        if s > 3e9:
            s = s * 0.52 - f(x, 2)
        if s > 4e9:
            s = s * 0.53 - f(x, 3)
        if s > 5e9:
            s = s * 0.54 - f(x, 4)
        if s > 6e9:
            s = s * 0.55 - f(x, 5)
        if s > 7e9:
            s = s * 0.56 - f(x, 6)
        if s > 8e9:
            s = s * 0.57 - f(x, 7)
        if s > 9e9:
            s = s * 0.58 - f(x, 8)
        if s > 10e9:
            s = s * 0.59 - f(x, 9)
        if s > 11e9:
            s = s * 0.60 - f(x, 10)
        if s > 12e9:
            s = s * 0.61 - f(x, 11)
        if s > 13e9:
            s = s * 0.62 - f(x, 12)
        if s > 14e9:
            s = s * 0.63 - f(x, 13)
        if s > 15e9:
            s = s * 0.64 - f(x, 14)
        if s > 16e9:
            s = s * 0.65 - f(x, 15)
        if s > 17e9:
            s = s * 0.66 - f(x, 16)
        if s > 18e9:
            s = s * 0.67 - f(x, 17)
        if s > 19e9:
            s = s * 0.68 - f(x, 18)
        if s > 20e9:
            s = s * 0.69 - f(x, 19)
        if s > 21e9:
            s = s * 0.70 - f(x, 20)
        if s > 22e9:
            s = s * 0.71 - f(x, 21)
        if s > 23e9:
            s = s * 0.72 - f(x, 22)
        if s > 24e9:
            s = s * 0.73 - f(x, 23)
        if s > 25e9:
            s = s * 0.74 - f(x, 24)
        if s > 26e9:
            s = s * 0.75 - f(x, 25)
        if s > 27e9:
            s = s * 0.76 - f(x, 26)
        if s > 28e9:
            s = s * 0.77 - f(x, 27)
        if s > 29e9:
            s = s * 0.78 - f(x, 28)
        if s > 30e9:
            s = s * 0.79 - f(x, 29)
        if s > 31e9:
            s = s * 0.80 - f(x, 30)
        if s > 32e9:
            s = s * 0.81 - f(x, 31)
        if s > 33e9:
            s = s * 0.82 - f(x, 32)
        if s > 34e9:
            s = s * 0.83 - f(x, 33)
        if s > 35e9:
            s = s * 0.84 - f(x, 34)
        if s > 36e9:
            s = s * 0.85 - f(x, 35)
        if s > 37e9:
            s = s * 0.86 - f(x, 36)
        if s > 38e9:
            s = s * 0.87 - f(x, 37)
        if s > 39e9:
            s = s * 0.88 - f(x, 38)
        if s > 40e9:
            s = s * 0.89 - f(x, 39)
    return s


@njit(cache=True)
def callback(x, i):
    return x * i


_F = static(callback)


@njit(cache=True)
def specialised(n, x):
    return loop(n, _F, x)


@njit(cache=True)
def plain(n, x):                         # the same with a plain dispatcher value: numba refuses to cache it
    return loop(n, callback, x)
"""


def test_static_callback_makes_the_caller_load_from_disk_in_a_second_process(tmp_path):
    pkg = tmp_path / "mods"
    pkg.mkdir()
    (pkg / "cbmod.py").write_text(_CALLBACK_MODULE)
    code = """
        import json, warnings
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            import cbmod
            a = cbmod.specialised(10, 2.0)
            b = cbmod.plain(10, 2.0)
        print(json.dumps({"a": a, "b": b, "hits": sum(cbmod.specialised.stats.cache_hits.values()),
                          "plain_hits": sum(cbmod.plain.stats.cache_hits.values()),
                          "refused": [str(x.message) for x in w if "dynamic globals" in str(x.message)]}))
    """
    first = _python(code, tmp_path / "cache", pkg)
    second = _python(code, tmp_path / "cache", pkg)
    assert first["a"] == second["a"] == first["b"] == 90.0
    assert first["hits"] == 0 and second["hits"] == 1            # compiled, then loaded with its callback
    assert second["plain_hits"] == 0                             # the plain dispatcher value: never cached
    assert any("plain" in m for m in first["refused"]) and not any("specialised" in m for m in first["refused"])


def test_disk_memo_gives_a_fresh_process_the_stored_result_read_only(tmp_path):
    code = """
        import json, os
        import numpy as np
        from tbcstudy.core.jit import disk_memo
        calls = []

        @disk_memo("test_memo", lambda n: ("n", n))
        def make(n):
            calls.append(n)
            return {"a": np.arange(float(n)) * np.pi}

        v = make(5)
        print(json.dumps({"computed": len(calls), "sum": float(v["a"].sum()), "writeable": v["a"].flags.writeable,
                          "same": make(5) is v}))
    """
    first = _python(code, tmp_path)
    second = _python(code, tmp_path)
    assert first["computed"] == 1 and second["computed"] == 0
    assert first["sum"] == second["sum"] == pytest.approx(10 * np.pi)
    assert not second["writeable"] and second["same"]
    off = _python(code, tmp_path, env={"TBCSTUDY_DISK_MEMO": "0"})
    assert off["computed"] == 1


def test_unused_old_cache_directories_are_pruned_and_recent_ones_kept(tmp_path):
    from tbcstudy.core import jit

    now = time.time()
    ages = {"0" * 16: 10 * 86400, "1" * 16: 9 * 86400, "2" * 16: 8 * 86400, "3" * 16: 7 * 86400,
            "4" * 16: 60.0, "5" * 16: 120.0}
    for name, age in ages.items():
        d = tmp_path / name
        d.mkdir()
        (d / "last_used").touch()
        os.utime(d / "last_used", (now - age, now - age))
    (tmp_path / "not-ours").mkdir()
    current = tmp_path / ("f" * 16)
    current.mkdir()
    jit._prune(tmp_path, current)
    left = {p.name for p in tmp_path.iterdir()}
    # the current one, the KEEP - 1 most recent (used a minute ago), and nothing old beyond them
    assert jit.KEEP == 4
    assert left == {"f" * 16, "4" * 16, "5" * 16, "3" * 16, "not-ours"}


def test_pin_blas_threads_sets_every_runtime_variable_before_numpy_loads(tmp_path):
    r = _python("""
        import json, os, sys
        from tbcstudy.core.jit import BLAS_THREAD_ENV, pin_blas_threads
        ok = pin_blas_threads(1)
        import numpy
        print(json.dumps({"ok": ok, "env": {k: os.environ.get(k) for k in BLAS_THREAD_ENV}}))
    """, tmp_path, env={"OMP_NUM_THREADS": "2", "OPENBLAS_NUM_THREADS": "2"})
    assert r["ok"] and set(r["env"].values()) == {"1"}
