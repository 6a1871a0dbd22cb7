"""Starting and stopping ROS 2 processes in the tests, each run isolated on its own domain."""

import os
import random
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from support.paths import ROOT

VENV = Path(sys.prefix)
#: the domains a run draws from: "LOW-HIGH" (two suites run side by side each take their own range)
DOMAIN_RANGE_VARIABLE = "AFC_TEST_ROS_DOMAINS"


def random_domain() -> int:
    """A random ROS_DOMAIN_ID from $AFC_TEST_ROS_DOMAINS ("LOW-HIGH", within 0-232), 1-101 when unset."""
    text = os.environ.get(DOMAIN_RANGE_VARIABLE, "1-101")
    try:
        low, high = (int(part) for part in text.split("-"))
    except ValueError:
        raise ValueError(f"{DOMAIN_RANGE_VARIABLE} must be LOW-HIGH, e.g. 102-150; got {text!r}") from None
    if not 0 <= low <= high <= 232:
        raise ValueError(f"{DOMAIN_RANGE_VARIABLE} must lie within 0-232 with LOW <= HIGH; got {text!r}")
    return random.randint(low, high)


def isolated_env(**extra: str) -> dict[str, str]:
    """This machine only, a random domain of its own, the venv as ROS prefix (its packages: the project's, editable)."""
    env = dict(os.environ)
    env.update(
        ROS_DOMAIN_ID=str(random_domain()),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        AMENT_PREFIX_PATH=f"{VENV}",
        PATH=f"{VENV / 'bin'}:{env.get('PATH', '')}",
        PYTHONUNBUFFERED="1",
    )
    env.update(extra)
    return env


def start_module(
    module: str, args: list[str], env: dict[str, str], log: Path, preexec: Callable[[], None] | None = None
) -> subprocess.Popen:
    """python -m MODULE ARGS, output to ``log`` (``preexec``: run in the child before exec)."""
    handle = log.open("w")
    return subprocess.Popen(
        [sys.executable, "-m", module, *args],
        env=env,
        stdout=handle,
        stderr=subprocess.STDOUT,
        cwd=ROOT,
        preexec_fn=preexec,
    )


def stop(*processes: subprocess.Popen, timeout: float = 15.0) -> list[int]:
    """SIGINT, wait, SIGKILL whatever is left; the exit codes."""
    for process in processes:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
    codes = []
    for process in processes:
        try:
            codes.append(process.wait(timeout=timeout))
        except subprocess.TimeoutExpired:
            process.kill()
            codes.append(process.wait())
    return codes


def descendant_running(pid: int, command_part: str) -> int:
    """The pid of the one process below ``pid`` (children, their children, ...) whose command line
    contains ``command_part``; AssertionError unless there is exactly one."""
    parents: dict[int, int] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue  # it exited meanwhile
        parents[int(stat.parent.name)] = int(fields[1])

    def below(candidate: int) -> bool:
        while candidate in parents and candidate != pid:
            candidate = parents[candidate]
        return candidate == pid

    found = []
    for candidate in parents:
        if candidate != pid and below(candidate):
            try:
                command = (Path("/proc") / str(candidate) / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if command_part in command:
                found.append(candidate)
    assert len(found) == 1, f"{len(found)} processes below {pid} run {command_part!r}"
    return found[0]


def run_sh(args: list[str], timeout: float = 240, **env: str) -> subprocess.CompletedProcess:
    """./run.sh ARGS on an isolated domain, output captured."""
    return subprocess.run(
        ["./run.sh", *args], cwd=ROOT, env=isolated_env(**env), capture_output=True, text=True, timeout=timeout
    )
