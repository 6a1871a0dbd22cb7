"""The kernels' ahead-of-time library: built from the kernels a process called, loaded without numba, the same numbers.

Each test runs its programs in fresh interpreters (the mode, library or just in time, is chosen when
the package is imported), on a cache root of its own where the test builds one.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from adaptive_force_control import compiled, kernel_cache
from adaptive_force_control.runners import kernel_library

#: a program printing, as JSON, the mode it ran in, whether numba was imported, and two kernels' results
PROGRAM = """
import json, sys
import numpy as np
from adaptive_force_control import compiled, small_linalg
matrix = np.array([[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]])
inverse = small_linalg.inverse(matrix[::1, ::1])
back = small_linalg.inverse(inverse)  # an array the library made is one the library takes
ahead = compiled.AHEAD_OF_TIME
view = small_linalg.inverse(np.asfortranarray(matrix))
numba_before = "numba" in sys.modules
other = small_linalg.smallest_singular_value(matrix) if "--other" in sys.argv else None
integers = np.array([[4, 1], [2, 3]])  # matmul is in the library, for float64 matrices only
product = small_linalg.matmul(integers, np.eye(2) * 0.5).tolist() if "--integers" in sys.argv else None
print(json.dumps({"product": product, "ahead": ahead, "after": compiled.AHEAD_OF_TIME, "numba_before": numba_before,
                  "numba": "numba" in sys.modules, "inverse": inverse.tolist(), "back": back.tolist(),
                  "view": view.tolist(), "builtin": type(small_linalg.inverse).__name__, "other": other}))
"""

#: builds a library of small_linalg.inverse and matmul alone (kernels the program calls), in the cache root given
BUILD = """
import numpy as np
from adaptive_force_control import small_linalg
from adaptive_force_control.runners import kernel_library
small_linalg.inverse(np.eye(3))
small_linalg.inverse(np.eye(3)[:, ::1].T)
small_linalg.matmul(np.eye(2), np.eye(2))
assert kernel_library.build(print) is not None
"""


def run(code: str, cache_root: Path, *arguments: str, **environment: str) -> subprocess.CompletedProcess:
    env = {key: value for key, value in os.environ.items() if key not in ("NUMBA_CACHE_DIR", "AFC_KERNELS")}
    env.update({kernel_cache.CACHE_VARIABLE: str(cache_root), **environment})
    return subprocess.run([sys.executable, "-c", code, *arguments], env=env, capture_output=True, text=True, check=True)


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cache root holding a library of small_linalg.inverse for these sources."""
    root = tmp_path_factory.mktemp("kernels")
    printed = run(BUILD, root, AFC_KERNELS="jit").stdout
    assert "kernels' library built" in printed, printed
    return root


def test_a_built_library_runs_the_kernels_without_numba_and_gives_the_same_numbers(built: Path):
    ahead = json.loads(run(PROGRAM, built).stdout)
    jit = json.loads(run(PROGRAM, built, AFC_KERNELS="jit").stdout)
    assert ahead["ahead"] and ahead["after"] and not ahead["numba"] and ahead["builtin"] != "CPUDispatcher"
    assert not jit["ahead"] and jit["numba"]
    assert ahead["inverse"] == jit["inverse"] == ahead["view"]  # bit for bit; any layout is taken
    expected = np.linalg.inv(np.array([[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]]))
    np.testing.assert_allclose(ahead["inverse"], expected, rtol=1e-13)
    np.testing.assert_allclose(ahead["back"], [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]], rtol=1e-13)


def test_a_kernel_the_library_lacks_hands_over_to_numba_at_its_first_call(built: Path):
    """smallest_singular_value is not in this library: its call imports numba, every kernel becomes a dispatcher."""
    ahead = json.loads(run(PROGRAM, built, "--other").stdout)
    jit = json.loads(run(PROGRAM, built, "--other", AFC_KERNELS="jit").stdout)
    assert ahead["ahead"] and not ahead["numba_before"]
    assert not ahead["after"] and ahead["numba"] and ahead["builtin"] == "CPUDispatcher"
    assert ahead["other"] == jit["other"]
    assert ahead["other"] == pytest.approx(min(np.linalg.svd([[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]])[1]))


def test_arguments_the_library_was_not_built_for_go_to_numba(built: Path):
    """An integer matrix, which the library's float64 code would misread, is multiplied by numba's dispatcher."""
    ahead = json.loads(run(PROGRAM, built, "--integers").stdout)
    assert ahead["ahead"] and not ahead["after"] and ahead["numba"]
    assert ahead["product"] == [[2.0, 0.5], [1.0, 1.5]]


def test_a_library_of_other_sources_is_not_loaded(built: Path):
    manifest_path = next(built.rglob(kernel_cache.LIBRARY_MANIFEST))
    manifest = json.loads(manifest_path.read_text())
    manifest_path.write_text(json.dumps({**manifest, "digest": "0" * 16}))
    try:
        assert not json.loads(run(PROGRAM, built).stdout)["ahead"]
    finally:
        manifest_path.write_text(json.dumps(manifest))


def test_a_library_that_does_not_load_is_reported_and_the_kernels_compile_just_in_time(built: Path):
    library_file = next(path for path in built.rglob(f"{kernel_library.MODULE}*.so"))
    kept = library_file.read_bytes()
    library_file.write_bytes(b"not an extension module")
    try:
        result = run(PROGRAM, built)
    finally:
        library_file.write_bytes(kept)
    assert not json.loads(result.stdout)["ahead"]
    assert "does not load" in result.stderr and "compiling just in time" in result.stderr


def test_the_library_takes_one_kind_of_arguments_per_kernel_whatever_the_layouts():
    """Two layouts (or a read-only view) of the same arrays are one export; two dtypes are left out, said why."""
    numba = compiled.numba_compiler()

    def twice(values, scale):
        return values * scale

    dispatcher = numba.njit(twice)
    matrix = np.arange(6.0).reshape(2, 3)
    readonly = matrix.copy()
    readonly.flags.writeable = False
    for argument in (matrix, matrix.T, readonly):
        dispatcher(argument, 2.0)
    exported, left_out = kernel_library.exports([("m:twice", dispatcher)])
    assert list(exported) == ["m:twice"] and not left_out
    assert all(
        getattr(kind, "layout", "A") == "A" and not getattr(kind, "readonly", False) for kind in exported["m:twice"]
    )
    dispatcher(np.arange(6).reshape(2, 3), 2.0)
    exported, left_out = kernel_library.exports([("m:twice", dispatcher)])
    assert not exported and "2 kinds of arguments" in left_out[0]


def test_a_library_of_no_kernels_means_numba_and_is_not_an_error(tmp_path: Path):
    """What a build that compiled nothing leaves (say, no C compiler): runs use numba's cache, nothing is reported."""
    folder = tmp_path / compiled.SOURCES_DIGEST / kernel_cache.LIBRARY_FOLDER
    folder.mkdir(parents=True)
    (folder / kernel_cache.LIBRARY_MANIFEST).write_text(json.dumps({"digest": compiled.SOURCES_DIGEST, "kernels": {}}))
    result = run(PROGRAM, tmp_path)
    assert not json.loads(result.stdout)["ahead"] and "does not load" not in result.stderr


def test_the_install_step_built_the_library_of_these_sources_and_runs_use_it():
    """./test.sh warmed the cache and built the library (a C compiler is there): a run imports it, not numba."""
    manifest = json.loads((kernel_cache.library_directory() / kernel_cache.LIBRARY_MANIFEST).read_text())
    assert manifest["digest"] == compiled.SOURCES_DIGEST
    assert "adaptive_force_control.control.step_kernels:controller_step" in manifest["kernels"]
    code = (
        "import sys\nfrom adaptive_force_control import compiled\n"
        "from adaptive_force_control.configuration.scenario import load_scenario, override_scenario\n"
        "from adaptive_force_control.runners.experiment import run\n"
        "run(override_scenario(load_scenario('config/scenarios/baseline.yaml'), {'experiment': {'duration': 0.05}}))\n"
        "print(compiled.AHEAD_OF_TIME, 'numba' in sys.modules)\n"
    )
    env = {key: value for key, value in os.environ.items() if key != "AFC_KERNELS"}
    printed = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    assert printed.split() == ["True", "False"]
