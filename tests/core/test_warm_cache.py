"""The install step's warm-up command: its refusals of bad options (the warm-up itself runs in every ./test.sh)."""

from __future__ import annotations

import subprocess
import sys

import pytest


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--samples", "1"], "--samples must be at least 2, got 1"),
        (["--library-workers", "0"], "--library-workers must be at least 1, got 0"),
        (["--scenarios-dir", "/nonexistent"], "no scenario files (*.yaml) in /nonexistent"),
    ],
)
def test_a_bad_option_is_refused_before_anything_is_compiled(arguments: list[str], message: str):
    result = subprocess.run(
        [sys.executable, "-m", "adaptive_force_control.runners.warm_cache", *arguments],
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
    )
    assert result.returncode == 2 and message in result.stderr
    assert "cache folder" not in result.stderr  # refused before it started
