"""How the core's per-sample maths is compiled: one decorator, a library built ahead of time, one on-disk cache.

Every compiled function of the core is a plain Python function decorated with ``kernel``, and
its compiled code *is* the implementation. ``NUMBA_DISABLE_JIT=1`` runs the very same functions
interpreted (for debugging and coverage); there is no separate interpreted copy. A process gets
the compiled code in one of two ways:

- **ahead of time** (the default once the install step has built it): the kernels the shipped
  scenarios call from Python are compiled by numba into extension modules of these sources
  (``runners.kernel_library``). A process imports them in milliseconds, without numba, and a kernel
  they hold is its module's function;
- **just in time**: numba compiles a kernel at its first call, or loads it from its on-disk cache.
  This is the way when no library of these sources is built, when ``AFC_KERNELS=jit`` asks for it
  (the install step warms the cache and builds the library that way), and from the first call of a
  kernel the library lacks, or from the moment compiled code is to run object mode (a URDF arm's
  plant reaches pinocchio so, which the library's code cannot): numba is then imported, every kernel
  becomes a numba dispatcher (each module's names are rebound to it) and is compiled, or loaded
  from the cache, at its first call.

The cache and the library live in a user cache folder (``kernel_cache``), one folder per digest of
the kernel layer's sources. Inside it a kernel's cache entries are found by its module's name, not
by its file's path (numba's default), and are valid for the sources' digest, not for the file's
modification time:
- the checkout and the copy of it that colcon installs for the ROS nodes share one warm cache;
- numba would check only a cached function's own file, while a caller's entry holds its callees'
  compiled code: with the digest, an edit to any module (or an upgrade) starts a fresh cache
  instead of leaving callers running an edited callee's old code.
"""

from __future__ import annotations

import contextlib
import importlib.machinery
import importlib.util
import json
import os
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from adaptive_force_control import kernel_cache

#: the state of the sources every cache entry and the library of this process are valid for
SOURCES_DIGEST = kernel_cache.sources_digest()

#: True when NUMBA_DISABLE_JIT=1: the kernels run as the plain Python they are written in (numba's own rule)
INTERPRETED = bool(int(os.environ.get("NUMBA_DISABLE_JIT", "0") or "0"))

#: the package whose kernels are compiled (and whose modules' names are rebound when numba takes over)
PACKAGE = __name__.split(".")[0]

F = TypeVar("F", bound=Callable)

#: each kernel's Python function and what ``kernel`` gave for it, in the order they were decorated
_KERNELS: list[tuple[Callable, Any]] = []
#: the numba dispatcher of each kernel's Python function, once just-in-time compilation is on
_DISPATCHERS: dict[Callable, Any] = {}
_numba = None


def kernel_key(function: Callable) -> str:
    """The name a kernel has in the ahead-of-time library's manifest: ``module:qualified name``."""
    return f"{function.__module__}:{function.__qualname__}"


def _load_library() -> dict[str, tuple[Callable, list]]:
    """The ahead-of-time library's function of each kernel it holds and the arguments it takes (see ``_guarded``),
    or nothing (no library of these sources)."""
    folder = kernel_cache.library_directory(SOURCES_DIGEST)
    manifest_path = folder / kernel_cache.LIBRARY_MANIFEST
    if not manifest_path.is_file():
        return {}
    try:
        manifest = json.loads(manifest_path.read_text())
        if manifest.get("digest") != SOURCES_DIGEST:
            return {}
        functions, modules = {}, {}
        for key, entry in manifest["kernels"].items():
            if entry["module"] not in modules:
                loader = importlib.machinery.ExtensionFileLoader(entry["module"], str(folder / entry["file"]))
                modules[entry["module"]] = importlib.util.module_from_spec(
                    importlib.util.spec_from_loader(entry["module"], loader)
                )
                loader.exec_module(modules[entry["module"]])
            module = modules[entry["module"]]
            functions[key] = getattr(module, entry["function"]), entry["arguments"]
        return functions
    except (OSError, ImportError, KeyError, AttributeError, ValueError) as error:
        print(
            f"adaptive_force_control: the kernels' library in {folder} does not load ({error}); compiling just in "
            "time instead (run the install step, ./test.sh or ./run.sh, to rebuild it)",
            file=sys.stderr,
        )
        return {}


_LIBRARY = {} if INTERPRETED or os.environ.get("AFC_KERNELS") == "jit" else _load_library()

#: True when this process runs the kernels from the ahead-of-time library (until numba takes over)
AHEAD_OF_TIME = bool(_LIBRARY)


def numba_compiler():
    """Import numba with its cache in the user cache folder and this package's cache locator; numba."""
    global _numba
    if _numba is not None:
        return _numba
    import warnings

    os.environ.setdefault("NUMBA_CACHE_DIR", str(kernel_cache.cache_directory(SOURCES_DIGEST)))
    import numba  # numba reads NUMBA_CACHE_DIR when it is imported: after the line above
    from numba.core import caching, config

    if not config.CACHE_DIR:  # numba was imported before this module: it read no cache folder then
        config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]

    class PackageCacheLocator(caching.UserProvidedCacheLocator):
        """numba's cache locator for this package's kernels: <cache dir>/<module path>, valid for SOURCES_DIGEST."""

        def __init__(self, py_func: Callable, py_file: str):
            super().__init__(py_func, py_file)
            self._cache_path = os.path.join(config.CACHE_DIR, *py_func.__module__.split("."))

        def get_source_stamp(self) -> str:
            return SOURCES_DIGEST

        @classmethod
        def from_function(cls, py_func: Callable, py_file: str) -> PackageCacheLocator | None:
            if not py_func.__module__.startswith(f"{PACKAGE}."):
                return None
            return super().from_function(py_func, py_file)

    if not any(locator.__name__ == "PackageCacheLocator" for locator in caching.CacheImpl._locator_classes):
        caching.CacheImpl._locator_classes.insert(0, PackageCacheLocator)
    # an object-mode block (plants.stage_terms) holds the GIL for its Python calls: numba says so at compile time
    warnings.filterwarnings("ignore", "Code running in object mode won't allow parallel execution", numba.NumbaWarning)
    _numba = numba
    return numba


class _ObjectModePlaceholder(contextlib.nullcontext):
    """``objmode`` while the library runs the kernels (never entered then: the library's code is compiled)."""


#: numba's object-mode block for a kernel's Python calls (``with objmode():``)
objmode: Any = _ObjectModePlaceholder() if AHEAD_OF_TIME else numba_compiler().objmode


def _dispatcher(function: Callable):
    """The numba dispatcher of a kernel (nopython, cached on disk, fastmath off: IEEE results, bit for bit)."""
    if function not in _DISPATCHERS:
        _DISPATCHERS[function] = numba_compiler().njit(cache=True, nogil=True)(function)
    return _DISPATCHERS[function]


def just_in_time() -> None:
    """Turn every kernel into its numba dispatcher: from now on numba compiles (or loads) each at its first call.

    Called at the first call of a kernel the library lacks, and before compiled code runs object
    mode (which the library's code cannot: plants.stage_terms). Nothing happens when numba compiles already.

    The package's modules name the library's functions and the placeholders: each such name is
    rebound to the dispatcher, so that numba finds dispatchers when it compiles a kernel's callers.
    """
    global AHEAD_OF_TIME, objmode
    if not AHEAD_OF_TIME:
        return
    placeholder, objmode, AHEAD_OF_TIME = objmode, numba_compiler().objmode, False
    replaced = {id(given): _dispatcher(function) for function, given in _KERNELS}
    replaced[id(placeholder)] = objmode
    for module in list(sys.modules.values()):
        if getattr(module, "__name__", "").startswith(f"{PACKAGE}."):
            for name, value in list(vars(module).items()):
                if id(value) in replaced:
                    setattr(module, name, replaced[id(value)])


#: what a library function's argument must be, by its manifest's kind (anything else goes to numba's dispatcher)
_ACCEPTED = {
    "int": (int, bool, np.int64, np.int32, np.intp, np.bool_),
    "float": (float, int, np.float64, np.int64),
    "bool": (bool, np.bool_),
}


def _conditions(expression: str, kind) -> list[str]:
    """Python conditions that ``expression`` is a value of the manifest's argument ``kind``."""
    if isinstance(kind, str):
        return [f"{expression}.__class__ in accepted[{kind!r}]"]
    if kind[0] == "array":  # ["array", dimensions, dtype]
        return [
            f"{expression}.__class__ is ndarray",
            f"{expression}.dtype == dtypes[{kind[2]!r}]",
            f"{expression}.ndim == {kind[1]}",
        ]
    checks = [f"isinstance({expression}, tuple)", f"len({expression}) == {len(kind[1])}"]
    for index, member in enumerate(kind[1]):
        checks += _conditions(f"{expression}[{index}]", member)
    return checks


def _guarded(library_function: Callable, arguments: list, function: Callable) -> Callable:
    """The library's function behind a check of its arguments: numba's dispatcher takes any call the library cannot.

    The library's code reads its arguments as the types it was built for, unchecked (an integer
    array would be read as floats): so each argument's kind, dtype and dimensions are checked
    first, in one generated condition (a microsecond or two), and any other call goes to numba's
    dispatcher, which compiles it just in time as numba would have.
    """
    names = [f"a{index}" for index in range(len(arguments))]
    listed = ", ".join(names)
    condition = " and ".join(
        check for name, kind in zip(names, arguments, strict=True) for check in _conditions(name, kind)
    )
    source = (
        f"def {function.__name__}({listed}):\n"
        f"    if {condition or 'True'}:\n"
        f"        return library_function({listed})\n"
        f"    just_in_time()\n"
        f"    return dispatcher(function)({listed})\n"
    )
    namespace = {
        "library_function": library_function,
        "accepted": _ACCEPTED,
        "ndarray": np.ndarray,
        "dtypes": {"float64": np.dtype(np.float64), "int64": np.dtype(np.int64)},
        "just_in_time": just_in_time,
        "dispatcher": _dispatcher,
        "function": function,
    }
    exec(compile(source, f"<library {kernel_key(function)}>", "exec"), namespace)
    guarded = namespace[function.__name__]
    guarded.__doc__, guarded.__wrapped__ = function.__doc__, function
    return guarded


class _CompiledAtFirstCall:
    """A kernel the ahead-of-time library lacks: at its first call numba takes over (``just_in_time``)."""

    __slots__ = ("function",)

    def __init__(self, function: Callable):
        self.function = function

    def __call__(self, *arguments):
        just_in_time()
        return _dispatcher(self.function)(*arguments)


def kernel(function: F) -> F:
    """The compiled ``function``: the library's, or numba's dispatcher (see the module docstring)."""
    if INTERPRETED or not AHEAD_OF_TIME:
        given = _dispatcher(function)
    else:
        built = _LIBRARY.get(kernel_key(function))
        given = _guarded(*built, function) if built else _CompiledAtFirstCall(function)
    _KERNELS.append((function, given))
    return given


def entry_points() -> list[tuple[str, Any]]:
    """Each kernel numba has compiled for a call from Python in this process: (kernel_key, dispatcher).

    A kernel compiled only inside its callers has no signatures of its own: after a run, these are
    the kernels Python called, with the argument types it called them with.
    """
    called = [(function, dispatcher) for function, dispatcher in _DISPATCHERS.items() if dispatcher.signatures]
    return [(kernel_key(function), dispatcher) for function, dispatcher in called]
