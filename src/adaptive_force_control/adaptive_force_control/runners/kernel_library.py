"""Build the kernels' ahead-of-time library: the kernels Python called in this process, as extension modules.

``runners.warm_cache`` runs every shipped scenario with numba compiling just in time, then calls
``build``: each kernel numba compiled for a call from Python (``compiled.entry_points()``) is
compiled again by numba's ahead-of-time compiler (``numba.pycc``, which needs a C compiler), for the
argument types it was called with but every array's layout left open ('A': any strides, so a view
is as welcome as a fresh array), into extension modules (one for each large kernel, one for the
small ones). The modules and their manifest (kernel -> module, function, argument kinds) go to
``kernel_cache.library_directory()``; ``compiled`` imports them in the processes that follow, which
then need neither numba nor its cache. The manifest is written last, so a build that fails or is
interrupted leaves no library that half loads. A kernel called with two kinds of arguments (two
layouts aside) is left out of the library, and is compiled just in time when it is called.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import shutil
import tempfile
import time
import warnings
from pathlib import Path

from adaptive_force_control import compiled, kernel_cache

#: the extension module's name (its file is <name><the interpreter's extension suffix>)
MODULE = "adaptive_force_control_kernels"


def library_type(numba_type):
    """The type a kernel is exported with for an argument (or result) of ``numba_type``; None if it cannot be."""
    from numba.core import types

    if isinstance(numba_type, types.Array):
        return numba_type.copy(layout="A", readonly=False) if numba_type.dtype in (types.float64, types.int64) else None
    if isinstance(numba_type, types.BaseTuple):
        members = [library_type(member) for member in numba_type.types]
        if any(member is None for member in members):
            return None
        if isinstance(numba_type, types.BaseNamedTuple):
            return types.NamedTuple(members, numba_type.instance_class)
        return types.Tuple(members)
    if numba_type in (types.boolean, types.int64, types.float64):
        return numba_type
    return None


def argument_kind(numba_type) -> str | list:
    """How the manifest names an exported argument type (``compiled`` checks each call's arguments against it)."""
    from numba.core import types

    if isinstance(numba_type, types.Array):
        return ["array", numba_type.ndim, str(numba_type.dtype)]
    if isinstance(numba_type, types.BaseTuple):
        return ["tuple", [argument_kind(member) for member in numba_type.types]]
    if isinstance(numba_type, types.Boolean):
        return "bool"
    return "int" if isinstance(numba_type, types.Integer) else "float"


def exports(entry_points: list[tuple[str, object]]) -> tuple[dict[str, tuple], list[str]]:
    """Each kernel's exported argument types, and a sentence for each kernel left out (and why)."""
    exported, left_out = {}, []
    for key, dispatcher in entry_points:
        kinds = {tuple(library_type(argument) for argument in signature) for signature in dispatcher.signatures}
        if len(kinds) != 1:
            left_out.append(f"{key}: called with {len(kinds)} kinds of arguments")
        elif None in next(iter(kinds)):
            left_out.append(f"{key}: an argument type the library cannot take ({dispatcher.signatures[0]})")
        else:
            exported[key] = next(iter(kinds))
    return exported, left_out


def _compile(task: tuple[str, list[tuple[str, str, tuple, object]], str]) -> tuple[list[str], str, float, str]:
    """Compile kernels into one extension module: (their keys, the module's file name, seconds, error)."""
    from numba.core.errors import NumbaPendingDeprecationWarning

    module, kernels, folder = task
    keys = [key for key, _, _, _ in kernels]
    started = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NumbaPendingDeprecationWarning)
            from numba.pycc import CC

            library = CC(module)
            library.output_dir = folder
            library.target_cpu = "host"  # built where it runs: in the user's cache folder, for these sources
            for key, name, arguments, result in kernels:
                library.export(name, result(*arguments))(_DISPATCHERS[key].py_func)
            warnings.simplefilter("ignore")
            library.compile()
        built = next(Path(folder).glob(f"{module}.*"))
    except Exception as error:  # a missing C compiler, a kernel pycc cannot take: the runs compile it just in time
        return keys, "", time.perf_counter() - started, f"{type(error).__name__}: {error}"
    return keys, built.name, time.perf_counter() - started, ""


#: the dispatchers of the kernels being built (the worker processes are forked: they have them too)
_DISPATCHERS: dict[str, object] = {}
#: kernels whose largest cache entry is smaller than this (bytes) share one module (each module costs seconds)
SMALL = 400_000


def estimated_cost(key: str) -> int:
    """How long a kernel takes to compile, as the size of its largest entry in numba's cache (0 if none)."""
    module, name = key.split(":")
    folder = kernel_cache.cache_directory(compiled.SOURCES_DIGEST).joinpath(*module.split("."))
    return max((path.stat().st_size for path in folder.glob(f"{module.rsplit('.', 1)[-1]}.{name}-*.nbc")), default=0)


def build(log=print, workers: int | None = None) -> Path | None:
    """Build the library of the kernels this process called; its folder, or None (and why, logged) when none built.

    One extension module per large kernel (LLVM takes far longer over one module of them all) and
    one for all the small ones (each module has a fixed cost of seconds), compiled by ``workers``
    forked processes (default one: each process compiles the kernels' shared callees again).
    """
    exported, left_out = exports(compiled.entry_points())
    _DISPATCHERS.clear()
    _DISPATCHERS.update(compiled.entry_points())
    entries, kinds = [], {}
    target = kernel_cache.library_directory(compiled.SOURCES_DIGEST)
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".library-", dir=target.parent))
    for index, (key, arguments) in enumerate(sorted(exported.items())):
        dispatcher = _DISPATCHERS[key]
        result = library_type(dispatcher.overloads[dispatcher.signatures[0]].signature.return_type)
        if result is None:
            left_out.append(f"{key}: its result type ({dispatcher.overloads[dispatcher.signatures[0]].signature})")
            continue
        entries.append((estimated_cost(key), (key, f"kernel_{index}", arguments, result)))
        kinds[key] = [argument_kind(argument) for argument in arguments]
    for sentence in left_out:
        log(f"left out of the kernels' library (compiled just in time instead): {sentence}")
    small = [entry for cost, entry in entries if cost < SMALL]
    large = [entry for cost, entry in sorted(entries, key=lambda item: -item[0]) if cost >= SMALL]
    groups = ([small] if small else []) + [[entry] for entry in large]
    tasks = [(f"{MODULE}_{index}", group, str(staging)) for index, group in enumerate(groups)]
    workers = workers or 1
    log(
        f"building the kernels' library: {len(entries)} kernels in {len(tasks)} modules ahead of time, "
        f"{workers} at a time (a few minutes) ..."
    )
    started, kernels = time.perf_counter(), {}
    names = {key: name for _, (key, name, _, _) in entries}
    with multiprocessing.get_context("fork").Pool(workers) as pool:
        for done, (keys, file, seconds, error) in enumerate(pool.imap_unordered(_compile, tasks), start=1):
            which = keys[0] if len(keys) == 1 else f"{len(keys)} small kernels"
            if error:
                log(f"  {done}/{len(tasks)} {which} not built ({error}): compiled just in time instead")
                continue
            for key in keys:
                kernels[key] = {
                    "module": file.split(".")[0],
                    "file": file,
                    "function": names[key],
                    "arguments": kinds[key],
                }
            log(f"  {done}/{len(tasks)} {which} ({seconds:.0f} s)")
    manifest = {"digest": compiled.SOURCES_DIGEST, "kernels": kernels}
    if not kernels:  # a manifest of no kernels: the install step does not try again for these sources
        for path in staging.iterdir():
            path.unlink()
        (staging / kernel_cache.LIBRARY_MANIFEST).write_text(json.dumps(manifest) + "\n")
        shutil.rmtree(target, ignore_errors=True)
        os.replace(staging, target)
        log("no kernels' library built: the runs load the kernels from numba's cache")
        return None
    (staging / kernel_cache.LIBRARY_MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    shutil.rmtree(target, ignore_errors=True)
    os.replace(staging, target)
    modules = len({entry["module"] for entry in kernels.values()})
    log(
        f"kernels' library built in {time.perf_counter() - started:.0f} s: "
        f"{len(kernels)} kernels, {modules} modules in {target}"
    )
    return target
