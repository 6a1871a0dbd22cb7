"""The architecture as the code has it: the layers' imports, the ROS-free parts, the modules' size.

Read from the sources (ast), not from a running interpreter, so a lazy import inside a
function counts as well.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from adaptive_force_control.kernel_cache import KERNEL_LAYER
from support.paths import ROOT

CORE = ROOT / "src" / "adaptive_force_control" / "adaptive_force_control"
ROS = ROOT / "src" / "adaptive_force_control_ros" / "adaptive_force_control_ros"
#: the core's layers, bottom up: a module may import its own layer's and the lower ones', never a higher one's
LAYERS = (
    KERNEL_LAYER,  # the compiled kernels' cache is keyed by this layer's sources alone
    ("simulation",),
    ("configuration",),
    ("analysis", "runners", "sweeps"),
)
#: the ROS package's modules that run without a ROS runtime (the bag tools on any machine)
ROS_FREE = (
    "interface/topic_names.py",
    "interface/message_values.py",
    "bags/bag_parameters.py",
    "bags/bag_reading.py",
    "bags/mcap_checkpoint_writer.py",
    "bags/mcap_file.py",
    "bags/message_definitions.py",
    "bags/recorded_qos.py",
    "replay/options.py",
    "replay/plan.py",
    "replay/playback_report.py",
    "replay/playback_timing.py",
    "analysis/analyze_bag.py",
    "analysis/bag_analysis.py",
    "analysis/bag_comparison.py",
    "analysis/bag_rerun.py",
    "analysis/command_comparison.py",
    "nodes/log_throttle.py",
    "nodes/controller_diagnostics.py",
    "nodes/realtime_process.py",
)
ROS_RUNTIME = ("rclpy", "rcl_interfaces", "rosgraph_msgs", "std_msgs", "sensor_msgs", "geometry_msgs", "std_srvs")
#: "no module over about 400 lines"
MAX_LINES = 410


def imported_modules(path: Path) -> set[str]:
    """Every module a file imports, anywhere in it (relative imports resolved within its package)."""
    tree = ast.parse(path.read_text())
    package = ".".join(path.relative_to(ROOT / "src").parts[1:-1])  # src/<distribution>/<package>/.../file.py
    modules = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parent, *([base] if base else [])])
            modules.add(base)
            modules.update(f"{base}.{alias.name}" for alias in node.names)
    return modules


def core_part(module: str) -> str | None:
    """The core's top-level part a module name belongs to (None: not the core)."""
    parts = module.split(".")
    return parts[1] if parts[0] == "adaptive_force_control" and len(parts) > 1 else None


def layer_of(part: str) -> int:
    return next(i for i, layer in enumerate(LAYERS) if part in layer)


def core_modules() -> list[Path]:
    return sorted(CORE.rglob("*.py"))


@pytest.mark.parametrize("path", core_modules(), ids=lambda path: str(path.relative_to(CORE)))
def test_a_core_module_imports_no_higher_layer_and_nothing_of_ros(path):
    own = core_part("adaptive_force_control." + ".".join(path.relative_to(CORE).with_suffix("").parts))
    if own == "__init__":
        return
    for module in imported_modules(path):
        top = module.split(".")[0]
        assert top not in (*ROS_RUNTIME, "adaptive_force_control_ros"), f"{path.name} imports {module}"
        part = core_part(module)
        if part is not None and part in {p for layer in LAYERS for p in layer}:
            assert layer_of(part) <= layer_of(own), f"{own}/{path.name} imports {module}, a higher layer"


def test_every_part_of_the_core_has_its_layer():
    parts = {path.stem if path.is_file() else path.name for path in CORE.iterdir() if not path.name.startswith("_")}
    parts.discard("__pycache__")
    assert parts == {part for layer in LAYERS for part in layer}


def test_the_control_layer_takes_built_objects_and_imports_no_configuration():
    for path in (CORE / "control").glob("*.py"):
        assert not any(core_part(m) in ("configuration", "runners", "sweeps") for m in imported_modules(path)), path


@pytest.mark.parametrize("name", ROS_FREE)
def test_the_bag_tools_and_message_values_need_no_ros_runtime(name):
    """These modules and whatever of the ROS package they import use no rclpy and no message classes."""
    seen, waiting = set(), [ROS / name]
    while waiting:
        path = waiting.pop()
        if path in seen:
            continue
        seen.add(path)
        for module in imported_modules(path):
            assert module.split(".")[0] not in ROS_RUNTIME, f"{name} needs {module} (through {path.name})"
            parts = module.split(".")
            if parts[0] == "adaptive_force_control_ros":
                for end in range(len(parts), 1, -1):
                    candidate = ROS.joinpath(*parts[1:end]).with_suffix(".py")
                    if candidate.is_file():
                        waiting.append(candidate)
                        break


@pytest.mark.parametrize("path", sorted(ROOT.glob("src/*/*/**/*.py")), ids=lambda p: str(p.relative_to(ROOT / "src")))
def test_no_module_is_over_about_400_lines(path):
    lines = len(path.read_text().splitlines())
    assert lines <= MAX_LINES, f"{path.relative_to(ROOT)} has {lines} lines: split it by what its parts do"
