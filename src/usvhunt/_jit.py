"""Compilation helpers: one place that decides how the compiled parts are built and cached.

The closed loop is composed from small numba functions ("parts") by factories in
:mod:`usvhunt.engine`. numba keys the on-disk cache of a closure on the pickled
contents of its free variables; a numba dispatcher pickles with a random per-process
UUID, so a closure over other compiled functions would miss the cache in every new
process (a fresh compile every run). Giving each dispatcher a UUID derived
from the package's source and the part's name makes those keys stable, and any edit
to a module that can change a kernel changes every key, so a stale kernel is never loaded
(host-side modules such as the CLI or the plots are left out: :data:`HOST_ONLY`).

The package's parts are cached on disk too, in a directory of their own per
:func:`source_digest` (:class:`_PartCache`): numba checks only the file that defines a
cached function, so a part cached beside its source could keep a stale copy of a callee
from another module; under the digest, an edit to any kernel module starts a new
directory. A new configuration then compiles only the closures it composes, not the
parts they call (docs/performance.md, "Compile latency"). A user's part is cached the same way,
under the digest of the user's own sources (:func:`usvhunt.parts.source_digest_of`, given
to :func:`part` as ``digest``): its directory, its dispatcher's UUID and so the keys of the
kernels composed with it all change when the user's module (or a sibling module it
imports) is edited.
"""

from __future__ import annotations

import contextlib
import glob
import hashlib
import inspect
import logging
import os
import shutil
import time
import types as types_mod
import uuid
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

import llvmlite.binding as llvm
import numba
from numba.core import cgutils, types
from numba.core.caching import CompileResultCacheImpl, FunctionCache, _CacheLocator
from numba.core.registry import CPUDispatcher
from numba.extending import intrinsic

_PACKAGE_DIR = Path(__file__).resolve().parent
_PACKAGE = __name__.rpartition(".")[0]

# LLVM vectorises a loop over several arrays only after checking at run time that they do
# not overlap, and gives up beyond 8 such checks; the lane kernel's loop reads and writes
# about 20 rows of its work arrays. These options raise the limits for this process
# (one check per loop entry, not per iteration); they change no result.
llvm.set_option("", "-runtime-memory-check-threshold=1024")
llvm.set_option("", "-vectorize-memory-check-threshold=1024")


#: Packages (folders of this package) that hold no compiled code and no value a kernel
#: captures, but for :data:`KERNEL_IN_HOST_PACKAGES`: the command line, the scenario and
#: simulation front ends, the statistics of results, the studies, the sweeps, the figures
#: and the RL environments.
HOST_PACKAGES = ("analysis", "cli", "envs", "scenario", "simulation", "studies", "sweep", "viz")

#: Modules of :data:`HOST_PACKAGES` that do compile code (part of the digest).
KERNEL_IN_HOST_PACKAGES = frozenset({"envs/_compiled.py"})

#: Host-side modules outside :data:`HOST_PACKAGES` (paths relative to the package): the
#: package front matter, the kind packages' ``__init__`` files (docstrings and re-exports),
#: the error and output helpers, the engine's argument checks and the ring's start poses.
#: (``errors.py`` is host-only although the kernels raise its ConfigError: a compiled raise
#: refers to the class by name, not by its source.)
_HOST_MODULES = frozenset(
    {
        "__init__.py", "__main__.py", "_moved.py", "errors.py", "output.py",
        "control/__init__.py", "geometry/__init__.py", "hulls/__init__.py",
        "invaders/__init__.py", "laws/__init__.py", "options/__init__.py",
        "engine/validate.py", "geometry/ring.py",
    }
)  # fmt: skip


def _host_only() -> frozenset[str]:
    found = {
        path.relative_to(_PACKAGE_DIR).as_posix()
        for package in HOST_PACKAGES
        for path in (_PACKAGE_DIR / package).rglob("*.py")
    }
    return frozenset((found - KERNEL_IN_HOST_PACKAGES) | _HOST_MODULES)


#: Modules (paths relative to the package) that hold no compiled code and no value a
#: kernel captures: editing them must not invalidate the compiled kernels
#: (``tests/test_engine.py`` checks that none of them uses numba). Every other module,
#: including any new one outside :data:`HOST_PACKAGES`, is part of :func:`source_digest`.
HOST_ONLY = _host_only()


def kernel_sources() -> list[Path]:
    """The package's ``.py`` files that can change a compiled kernel, in name order."""
    return [
        path
        for path in sorted(_PACKAGE_DIR.rglob("*.py"))
        if path.relative_to(_PACKAGE_DIR).as_posix() not in HOST_ONLY
    ]


@cache
def source_digest() -> str:
    """SHA-256 over :func:`kernel_sources` (names and contents)."""
    h = hashlib.sha256()
    for path in kernel_sources():
        h.update(path.relative_to(_PACKAGE_DIR).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


#: The longest variant tag in a compiled function's name (a longer key, as those naming
#: user parts, is cut and ends with a hash of the whole key).
_MAX_TAG = 120


def _rename(fn: Callable, key: str) -> Callable:
    """Make the function's name unique to ``key`` before numba sees it.

    numba derives compiled symbol names from the qualified name; two variants of one
    factory closure compiled in different processes would otherwise share symbols, and a
    process that loads both from the cache would run the first for the second
    (numba/numba#10486, reproduced here with paper-sinusoidal / paper-disturbed).
    """
    if key:
        tag = "".join(ch if ch.isalnum() else "_" for ch in key)
        if len(tag) > _MAX_TAG:  # numba's cache file names carry it: keep them < 255 bytes
            tag = f"{tag[: _MAX_TAG - 17]}_{hashlib.sha256(key.encode()).hexdigest()[:16]}"
        fn.__name__ = f"{fn.__name__}__{tag}"
        fn.__qualname__ = f"{fn.__qualname__}__{tag}"
    return fn


def _stabilise(dispatcher: Any, fn: Callable, key: str, digest: str = "") -> Any:
    # ``digest``: a user part's source digest (its code is not in source_digest()).
    name = f"{source_digest()}:{digest}:{fn.__module__}.{fn.__qualname__}:{key}"
    try:
        dispatcher._set_uuid(str(uuid.uuid5(uuid.NAMESPACE_URL, name)))
    except (AttributeError, AssertionError):  # pragma: no cover - numba internals moved
        pass  # caching then misses (tests/test_engine.py::test_cache_hits notices), still correct
    return dispatcher


#: Age [s] beyond which the part cache of another source digest is removed (a day).
STALE_SECONDS = 86_400.0


def _age(path: str) -> float:
    try:
        return time.time() - os.stat(path).st_mtime
    except OSError:
        return 0.0


class _DigestLocator(_CacheLocator):
    """Where numba would cache a function, one directory down: ``usvhunt-parts-<digest>``.

    The first process to use a new digest removes the directories of other digests that
    have not been written to for :data:`STALE_SECONDS` (a process of another version may
    still be using a recent one). A user's part has a subclass of its own
    (:func:`_user_cache`): ``usvhunt-user-<module>-<digest>``, the digest over the package's
    and the user's sources.
    """

    #: The directory's name before the digest (the stale ones removed have it too).
    prefix = "usvhunt-parts-"

    def __init__(self, inner: _CacheLocator) -> None:
        self._inner = inner
        # numba names the source file in its "cannot cache" warning (a part that uses
        # a large global array, say); without it that warning is an AttributeError.
        self._py_file = getattr(inner, "_py_file", "<unknown>")

    def digest(self) -> str:
        """The digest naming the directory."""
        return source_digest()[:20]

    def ensure_cache_path(self) -> None:
        path = self.get_cache_path()
        if not os.path.isdir(path):
            parent = os.path.dirname(path)
            for old in os.listdir(parent) if os.path.isdir(parent) else ():
                stale = os.path.join(parent, old)
                if old.startswith(self.prefix) and _age(stale) > STALE_SECONDS:
                    shutil.rmtree(stale, ignore_errors=True)
        super().ensure_cache_path()

    def get_cache_path(self) -> str:
        return os.path.join(self._inner.get_cache_path(), f"{self.prefix}{self.digest()}")

    def get_source_stamp(self) -> Any:
        return self._inner.get_source_stamp()

    def get_disambiguator(self) -> str:
        return self._inner.get_disambiguator()

    @classmethod
    def from_function(cls, py_func: Callable, py_file: str) -> _DigestLocator | None:
        # numba's own locators, in its order (each checks that its directory is writable)
        for locator in CompileResultCacheImpl._locator_classes:
            inner = locator.from_function(py_func, py_file)
            if inner is not None:
                return cls(inner)
        return None


#: Where the notices of the disk caches go (one line each, on stderr unless the host
#: application configures logging): a cache that cannot be written, or a corrupt entry.
log = logging.getLogger("usvhunt")


class _CheckedCache(FunctionCache):
    """numba's function cache, robust to a damaged entry.

    A truncated or overwritten index (``.nbi``) or data file (``.nbc``) made numba raise
    (``UnpicklingError``, ``EOFError``, ...) on every run. Here such an entry is moved
    aside (``<file>.corrupt``, replacing an older one), one line says where, and the
    function is compiled and saved anew. A save that fails (a full or read-only disk) is
    reported once and the compiled code is used uncached.
    """

    def _entry_files(self) -> list[str]:
        """The index file and the data files of this function in the cache directory."""
        index = self._cache_file._index_path
        stem = os.path.basename(index)[: -len(".nbi")]
        data = glob.glob(os.path.join(glob.escape(self._cache_path), glob.escape(stem) + ".*.nbc"))
        return [index, *sorted(data)]

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        """The cached compile result of ``sig``, or None (a corrupt entry is set aside)."""
        try:
            return super().load_overload(sig, target_context)
        except Exception as exc:  # any damage: unpickling, a rebuild of garbage
            moved = []
            for path in self._entry_files():
                with contextlib.suppress(OSError):
                    os.replace(path, path + ".corrupt")
                    moved.append(os.path.basename(path))
            log.warning(
                "usvhunt: corrupt kernel cache entry %s (%s: %s): %d file(s) moved aside "
                "(*.corrupt), recompiling",
                self._cache_file._index_path, type(exc).__name__, exc, len(moved),
            )  # fmt: skip
            return None

    def save_overload(self, sig: Any, data: Any) -> None:
        """Save as numba does; a failure is reported (once per process), not raised."""
        try:
            super().save_overload(sig, data)
        except OSError as exc:
            _notice_once(
                f"usvhunt: cannot write the kernel cache in {self._cache_path} "
                f"({exc.strerror or exc}): compiling without it"
            )


class _KernelCache(_CheckedCache):
    """numba's own function cache (its locators), with :class:`_CheckedCache`'s checks."""

    _impl_class = CompileResultCacheImpl


@cache
def _notice_once(message: str) -> None:
    log.warning("%s", message)


class _CacheHealth:
    """What this process found of the disk cache: False once a cache could not be made."""

    writable = True


def _uncached() -> None:
    _CacheHealth.writable = False
    _notice_once(UNCACHED)


def cache_writable() -> bool:
    """Whether every kernel and part compiled so far in this process has a disk cache."""
    return _CacheHealth.writable


#: Said once when no cache directory can be written (a read-only install, HOME read-only).
UNCACHED = (
    "usvhunt: no writable cache directory for the compiled kernels (neither the "
    "package's __pycache__ nor the user cache, e.g. ~/.cache/numba): compiling without a "
    "disk cache, so every run compiles; set NUMBA_CACHE_DIR to a writable directory"
)


class _PartCacheImpl(CompileResultCacheImpl):
    _locator_classes = (_DigestLocator,)


class _PartCache(_CheckedCache):
    """numba's function cache in the :class:`_DigestLocator` directory."""

    _impl_class = _PartCacheImpl


@cache
def _user_cache(module: str, digest: str) -> type[_PartCache]:
    """The cache class of a user's part of ``module`` whose sources have ``digest``.

    numba checks only the time stamp of the file that defines a cached function; keyed on
    the digest of the user's sources (and of the package's), an edit to any of them, a
    sibling module included, starts a new directory, so a stale copy is never loaded.
    """
    combined = hashlib.sha256(f"{source_digest()}:{digest}".encode()).hexdigest()[:20]
    tag = "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in module)
    locator = type(
        "_UserDigestLocator",
        (_DigestLocator,),
        {"prefix": f"usvhunt-user-{tag}-", "digest": lambda self: combined},
    )
    impl = type("_UserCacheImpl", (CompileResultCacheImpl,), {"_locator_classes": (locator,)})
    return type("_UserPartCache", (_PartCache,), {"_impl_class": impl})


def _foreign(fn: Callable) -> bool:
    """Whether ``fn`` is, or captures, compiled code from outside this package.

    Code that can change with a module :func:`source_digest` does not cover, unless it is
    a user's part compiled with its source digest (:func:`part`'s ``digest``): that digest
    is in its dispatcher's UUID, so in the cache keys of every closure composed with it.
    """
    if fn.__module__ != _PACKAGE and not (fn.__module__ or "").startswith(_PACKAGE + "."):
        return True
    cells = [c.cell_contents for c in fn.__closure__ or () if c.cell_contents is not None]
    while cells:
        value = cells.pop()
        if isinstance(value, (tuple, list)):
            cells.extend(value)
        elif isinstance(value, CPUDispatcher) and getattr(value, "_foreign", True):
            return True  # a user's part, or a dispatcher that is not a part
    return False


def _cacheable(fn: Callable) -> bool:
    """Whether ``fn`` is package code in a module that :func:`source_digest` covers."""
    if _foreign(fn):
        return False
    try:
        path = Path(inspect.getfile(fn)).resolve()
        rel = path.relative_to(_PACKAGE_DIR).as_posix()
    except (TypeError, ValueError, OSError):
        return False  # generated code ("<string>")
    return path.is_file() and rel not in HOST_ONLY


def part(
    fn: Callable | None = None,
    *,
    key: str = "",
    inline: bool = False,
    boundscheck: bool = False,
    digest: str = "",
    error_model: str = "numpy",
) -> Any:
    """Compile ``fn`` as a kernel part: nopython mode, cached on disk, stable identity.

    Factories that build several variants of one closure pass a ``key`` naming the variant.
    ``inline=True`` marks the part ``alwaysinline`` for LLVM, whatever its inlining
    heuristics would decide (use as ``@part(inline=True)``); the lane kernel vectorises
    only a loop whose parts are all inlined. (numba's own ``inline="always"`` gives the
    same speed but triples the compile time of the parallel kernels.) ``boundscheck``
    checks every index (user parts: an index beyond a row raises IndexError, not a read
    of other memory). ``error_model="python"`` makes a division by zero raise
    ZeroDivisionError (user parts) instead of numpy's inf or 0. The package's own parts
    are cached (:class:`_PartCache`), and a user's part given its ``digest``
    (:func:`usvhunt.parts.source_digest_of`; in :func:`_user_cache`); other code from
    outside the package is not.
    """
    if fn is None:
        return lambda f: part(
            f, key=key, inline=inline, boundscheck=boundscheck, digest=digest,
            error_model=error_model,
        )  # fmt: skip
    fn = _rename(fn, key)
    options: dict[str, Any] = {"cache": False, "error_model": error_model}
    if inline:
        options["forceinline"] = True
    if boundscheck:
        options["boundscheck"] = True
    # Parts run inside kernels: no CPython or C wrapper is generated for them (the wrappers
    # box and unbox every array bundle: docs/performance.md, "Compile latency").
    dispatcher = numba.njit(no_cpython_wrapper=True, no_cfunc_wrapper=True, **options)(fn)
    dispatcher.__class__ = PartDispatcher
    dispatcher._python_options = options
    dispatcher._foreign = _foreign(fn) and not digest
    dispatcher._user_digest = digest
    dispatcher._cache_pending = True  # the disk cache is set up at the first compile
    return _stabilise(dispatcher, fn, key, digest)


def body(fn: Callable, *, key: str) -> Any:
    """A copy of ``fn`` that numba inlines into the IR of its one caller (``inline="always"``).

    The serial entry points call the per-scenario or per-block loop once, the parallel ones
    call the same loop as a part from ``prange``. Called as a part from the serial entry
    point too, LLVM would optimise the loop and emit its machine code twice, in the part's
    library and again in the entry point's that links it in (docs/performance.md,
    "Compile latency"). Inlined before typing, it is compiled once,
    as the entry point. (numba's IR inlining of every part, not only this one, compiled
    slower.) ``key`` names the variant, as for :func:`part`.
    """
    copy = types_mod.FunctionType(
        fn.__code__, fn.__globals__, f"{fn.__name__}_body", fn.__defaults__, fn.__closure__
    )
    copy.__qualname__ = f"{fn.__qualname__}_body"
    copy = _rename(copy, key)
    dispatcher = numba.njit(
        inline="always", error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True
    )(copy)
    dispatcher._foreign = _foreign(copy)  # what the kernel calling it captures (kernel)
    return _stabilise(dispatcher, copy, key)


class PartDispatcher(CPUDispatcher):
    """A part's dispatcher: compiled code has no wrappers; a call from Python still works.

    A kernel calls the part's own compiled code. A call from Python (tests, the host side)
    goes to a twin compiled from the same function with the usual wrappers, made on the
    first such call: the same code, so the same results.
    """

    def disk_cache(self) -> Any:
        """The part's disk cache: a :class:`_PartCache`, or numba's null cache (not cached).

        Set up on first use, not at import: finding a module's file and the cache directory
        for each of the package's parts would slow every start.
        """
        pending = self.__dict__.pop("_cache_pending", False)
        digest = self.__dict__.get("_user_digest", "")
        if pending and (digest or _cacheable(self.py_func)):
            cls = _user_cache(self.py_func.__module__, digest) if digest else _PartCache
            try:
                self._cache = cls(self.py_func)
            except RuntimeError:  # no writable cache directory: compile, uncached
                _uncached()
        return self._cache

    def compile(self, sig: Any) -> Any:
        """Compile as numba does, once :meth:`disk_cache` is set up (loading from it if it can)."""
        self.disk_cache()
        return super().compile(sig)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        twin = self.__dict__.get("_python_twin")
        if twin is None:
            twin = self._python_twin = numba.njit(**self._python_options)(self.py_func)
        return twin(*args, **kwargs)


def kernel(fn: Callable, *, key: str, parallel: bool = False, cache: bool = True) -> Any:
    """Compile a composed closure ``fn`` with an on-disk cache entry keyed by ``key``.

    ``key`` must name every build-time option captured by the closure. A kernel composed
    with a user's part is cached too: its key and its parts' UUIDs carry the digest of the
    user's sources (:func:`part`), so an edited module makes a new entry; one that captures
    code no digest covers is not cached. ``cache=False`` compiles without a disk cache.
    """
    fn = _rename(fn, key)
    disp = numba.njit(parallel=parallel, error_model="numpy")(fn)
    # A kernel that captures code no digest covers (a part without a source file) is not.
    if cache and not _foreign(fn):
        # What numba.njit(cache=True) does (Dispatcher.enable_caching), with a checked
        # cache; without a writable location numba raises RuntimeError ("no locator
        # available"): the kernel is then compiled uncached, as a part is.
        try:
            disp._cache = _KernelCache(fn)
        except RuntimeError:
            _uncached()
    return _stabilise(disp, fn, key)


@intrinsic
def borrow(typingctx, value):
    """The same array without its reference count: a view whose memory-info pointer is null.

    numba counts references to an array with atomic increments and decrements at every
    call of a compiled function that takes it; in the kernels, whose parts are separate
    functions taking a dozen arrays, those atomics took half the time (``perf``; in the
    parallel kernel all threads hit the same counter). A borrowed array is only valid
    while its owner is alive: the kernels borrow the arrays they were passed, and scratch
    arrays that they keep alive with :func:`keep_alive`.

    ``value`` may also be a tuple or NamedTuple of arrays (a
    :class:`~usvhunt.layout.KernelArrays`, a kernel's scratch): the same tuple with every
    member borrowed, so that a bundle is borrowed whole, whatever its fields.
    """
    if isinstance(value, types.Array):

        def codegen(context, builder, signature, args):
            return _borrowed(context, builder, value, args[0])

        return value(value), codegen
    if isinstance(value, types.BaseTuple) and all(isinstance(t, types.Array) for t in value):

        def codegen_tuple(context, builder, signature, args):
            out = args[0]
            for k, member in enumerate(value):
                item = _borrowed(context, builder, member, builder.extract_value(out, k))
                out = builder.insert_value(out, item, k)
            return out

        return value(value), codegen_tuple
    return None


def _borrowed(context: Any, builder: Any, array: Any, value: Any) -> Any:
    """The LLVM value of ``array`` (a numba Array type) ``value`` with a null memory-info."""
    out = context.make_array(array)(context, builder, value=value)
    out.meminfo = cgutils.get_null_value(out.meminfo.type)
    return out._getvalue()


@part
def keep_alive(owner) -> None:
    """A use of ``owner`` where it is called, so numba frees it no earlier (see borrow)."""
