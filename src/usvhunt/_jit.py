"""Compilation helpers: one place that decides how the compiled parts are built and cached.

The closed loop is composed from small numba functions ("parts") by factories in
:mod:`usvhunt.engine`. numba keys the on-disk cache of a closure on the pickled
contents of its free variables; a numba dispatcher pickles with a random per-process
UUID, so a closure over other compiled functions would miss the cache in every new
process (measured: a fresh compile every run). Giving each dispatcher a UUID derived
from the package's source and the part's name makes those keys stable, and any edit
to the package's source changes every key, so a stale kernel is never loaded.

Parts themselves are not cached on disk: numba only checks the timestamp of the file
that defines a cached function, so a cached part could keep a stale copy of a callee
from another module. They are compiled inside the (cached) kernels anyway.
"""

from __future__ import annotations

import hashlib
import uuid
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

import numba

_PACKAGE_DIR = Path(__file__).resolve().parent


@cache
def source_digest() -> str:
    """SHA-256 over every ``.py`` file of the package, in name order."""
    h = hashlib.sha256()
    for path in sorted(_PACKAGE_DIR.rglob("*.py")):
        h.update(path.relative_to(_PACKAGE_DIR).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _rename(fn: Callable, key: str) -> Callable:
    """Make the function's name unique to ``key`` before numba sees it.

    numba derives compiled symbol names from the qualified name; two variants of one
    factory closure compiled in different processes would otherwise share symbols, and a
    process that loads both from the cache would run the first for the second
    (numba/numba#10486, reproduced here with paper-sinusoidal / paper-disturbed).
    """
    if key:
        tag = "".join(ch if ch.isalnum() else "_" for ch in key)
        fn.__name__ = f"{fn.__name__}__{tag}"
        fn.__qualname__ = f"{fn.__qualname__}__{tag}"
    return fn


def _stabilise(dispatcher: Any, fn: Callable, key: str) -> Any:
    name = f"{source_digest()}:{fn.__module__}.{fn.__qualname__}:{key}"
    try:
        dispatcher._set_uuid(str(uuid.uuid5(uuid.NAMESPACE_URL, name)))
    except (AttributeError, AssertionError):  # pragma: no cover - numba internals moved
        pass  # caching then misses (tests/test_engine.py::test_cache_hits notices), still correct
    return dispatcher


def part(fn: Callable, *, key: str = "") -> Any:
    """Compile ``fn`` as a kernel part: nopython mode, not cached on disk, stable identity.

    Factories that build several variants of one closure pass a ``key`` naming the variant.
    """
    fn = _rename(fn, key)
    return _stabilise(numba.njit(cache=False, error_model="numpy")(fn), fn, key)


def kernel(fn: Callable, *, key: str, parallel: bool = False) -> Any:
    """Compile a composed closure ``fn`` with an on-disk cache entry keyed by ``key``.

    ``key`` must name every build-time option captured by the closure.
    """
    fn = _rename(fn, key)
    disp = numba.njit(cache=True, parallel=parallel, error_model="numpy")(fn)
    return _stabilise(disp, fn, key)
