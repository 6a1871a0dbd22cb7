"""Waiting for something that happens in another process or node: poll until it holds, or fail saying what."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Callable


def poll_until(
    condition: Callable[[], bool],
    what: str,
    timeout: float = 30.0,
    between: Callable[[], object] | None = None,
    period: float = 0.05,
    process: subprocess.Popen | None = None,
) -> None:
    """Return once ``condition()`` holds; call ``between()`` (default: sleep ``period``) until then. Fail the
    test naming ``what`` after ``timeout`` seconds, or as soon as ``process`` (if given) has exited."""
    deadline = time.monotonic() + timeout
    while not condition():
        if process is not None and process.poll() is not None:
            raise AssertionError(f"the process exited with status {process.returncode} before {what}")
        assert time.monotonic() < deadline, f"timed out after {timeout} s waiting for {what}"
        if between is None:
            time.sleep(period)
        else:
            between()
