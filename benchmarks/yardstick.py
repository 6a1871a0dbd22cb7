"""Running a checkout's own sources in a fresh interpreter, for the benchmarks that time a yardstick beside this tree.

A yardstick is another checkout of the project (say ``git worktree add /tmp/yardstick 7e93cc3``); its two
source folders go first on PYTHONPATH of this venv's Python. A module that exists only in this tree is
then still found through the venv's editable install, so the code run must import only what the
yardstick has.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path


def tree_env(tree: Path) -> dict[str, str]:
    """This process's environment with ``tree``'s sources first on the path (output unbuffered); SystemExit
    naming the folder if ``tree`` holds no such sources (the run would silently time this tree instead)."""
    sources = [tree / "src" / "adaptive_force_control", tree / "src" / "adaptive_force_control_ros"]
    missing = [str(path) for path in sources if not (path / path.name).is_dir()]
    if missing:
        raise SystemExit(
            f"{tree}: not a checkout of this project (no {', '.join(missing)}); make one with "
            "`git worktree add --detach /tmp/yardstick 7e93cc3`"
        )
    return {**os.environ, "PYTHONPATH": ":".join(str(path) for path in sources), "PYTHONUNBUFFERED": "1"}


def run_json(tree: Path, code: str, *arguments: str) -> dict:
    """``python -c CODE ARGUMENTS`` on ``tree``'s sources; the JSON object its last output line prints."""
    result = subprocess.run(
        [sys.executable, "-c", code, *arguments], env=tree_env(tree), capture_output=True, text=True, check=False
    )
    if result.returncode != 0:
        raise SystemExit(f"the run in {tree} failed:\n{result.stderr[-2000:]}")
    return json.loads(result.stdout.strip().splitlines()[-1])
