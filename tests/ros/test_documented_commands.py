"""Every shell command of README.md and docs/*.md runs as written, from a fresh copy of the project.

The commands are the lines of the ``bash``/``sh`` code blocks (comment-only lines skipped), run
in order, the README first, then the pages of docs/ by name, in one copy of the project's files
(git's tracked and untracked-but-not-ignored files, as a fresh clone has them; ``.venv`` linked
to this one, so nothing is installed again), so that a later command may read what an earlier
one wrote. ``./run.sh`` commands that run a scenario get ``--duration 0.5`` (replacing theirs):
the test is that they run, not what they compute. A line that cannot run here says why in the
doc: a block after ``<!-- not run by the docs test: REASON -->``, or a line whose comment holds
``(not run by the docs test: REASON)``. Every code block says what it holds (``bash``,
``yaml``, ``text`` ...), so that no command hides in an unlabeled one. A command that two pages
give alike runs once.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from support.paths import ROOT
from support.ros_processes import isolated_env

SHELL_BLOCKS = ("bash", "sh", "shell", "console")
BLOCK_NOTE = re.compile(r"<!--\s*not run by the docs test:\s*(?P<reason>.+?)\s*-->")
LINE_NOTE = re.compile(r"\(not run by the docs test:\s*(?P<reason>[^)]+)\)")
#: the simulated time (s) a documented run gets here
SHORT_DURATION = "0.5"
#: options of ./run.sh after which it runs no scenario (nothing to shorten)
NO_DURATION = ("--replay", "--replay-controller", "--help", "-h")
TIMEOUT = 300


@dataclass(frozen=True)
class Command:
    doc: str
    line: int
    text: str
    not_run: str | None  # the reason the doc gives, or None


def documents() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def commands_of(path: Path) -> list[Command]:
    """The shell commands of a page, each with the doc's reason not to run it, if any."""
    lines = path.read_text().splitlines()
    found, block, note, pending = [], None, None, ""
    for number, line in enumerate(lines, start=1):
        fence = line.strip().startswith("```")
        if block is None:
            if fence:
                info = line.strip()[3:].strip()
                assert info, f"{path.name}:{number}: a code block without its kind (bash, yaml, text, ...)"
                block = info
                continue
            match = BLOCK_NOTE.search(line)
            if match:
                note = match["reason"]
            elif line.strip():
                note = None
            continue
        if fence:
            block, note = None, None
            continue
        if block not in SHELL_BLOCKS or not line.strip() or line.strip().startswith("#"):
            continue
        pending += line.rstrip().removesuffix("\\") + (" " if line.rstrip().endswith("\\") else "")
        if line.rstrip().endswith("\\"):
            continue
        line_note = LINE_NOTE.search(pending)
        found.append(Command(path.name, number, pending.strip(), note or (line_note["reason"] if line_note else None)))
        pending = ""
    return found


def runnable(command: str) -> str:
    """The command with a short simulated time where it runs a scenario through ./run.sh."""
    words = shlex.split(command, comments=True)
    if words[0] == "./run.sh" and not any(word in NO_DURATION for word in words):
        if "--duration" in words:
            words[words.index("--duration") + 1] = SHORT_DURATION
        else:
            words += ["--duration", SHORT_DURATION]
    return shlex.join(words)


def fresh_copy(target: Path) -> Path:
    """The project's files as a fresh clone has them (git's tracked and untracked-unignored files)."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        check=True,
    ).stdout.decode()
    for name in filter(None, listed.split("\0")):
        source = ROOT / name
        if source.is_symlink():
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            (target / name).symlink_to(source.readlink())
        elif source.is_file():
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            (target / name).write_bytes(source.read_bytes())
            (target / name).chmod(source.stat().st_mode)
    (target / ".venv").symlink_to(Path(sys.prefix))
    return target


ALL = [command for path in documents() for command in commands_of(path)]


def test_every_code_block_says_what_it_holds_and_every_skipped_command_says_why():
    assert ALL, "no command found in the docs"
    for command in ALL:
        assert command.not_run is None or command.not_run.strip(), f"{command.doc}:{command.line}: no reason"


def test_every_documented_command_runs_as_written_from_a_fresh_copy(tmp_path):
    copy = fresh_copy(tmp_path / "clone")
    env = isolated_env()
    env.pop("AMENT_PREFIX_PATH", None)  # what a user's shell has: the scripts set it themselves
    env.pop("PYTHONPATH", None)
    ran, skipped = [], []
    for command in ALL:
        if command.not_run is not None:
            skipped.append(f"{command.doc}:{command.line}: {command.not_run}")
            continue
        text = runnable(command.text)
        if text in ran:  # the same command again (a page repeating another's): it ran already
            continue
        started = time.monotonic()
        result = subprocess.run(
            ["bash", "-c", text], cwd=copy, env=env, capture_output=True, text=True, timeout=TIMEOUT
        )
        elapsed = time.monotonic() - started
        print(f"{elapsed:6.1f} s  {command.doc}:{command.line}: {text}")
        output = (result.stdout + result.stderr)[-3000:]
        assert result.returncode == 0, f"{command.doc}:{command.line}: `{text}` exited {result.returncode}:\n{output}"
        ran.append(text)
    print("not run here:\n  " + "\n  ".join(skipped))
    assert len(ran) >= 20


@pytest.mark.parametrize(
    ("command", "expected"),
    [
        ("./run.sh", "./run.sh --duration 0.5"),
        ("./run.sh --duration 4.0 --out out/x   # a comment", "./run.sh --duration 0.5 --out out/x"),
        ("./run.sh --replay out/b.mcap --rate 2", "./run.sh --replay out/b.mcap --rate 2"),
        (
            ".venv/bin/analyze_bag --rerun b.mcap --set 'force_gain=[0.04]'",
            ".venv/bin/analyze_bag --rerun b.mcap --set 'force_gain=[0.04]'",
        ),
    ],
)
def test_runs_are_shortened_and_the_rest_left_as_written(command, expected):
    assert runnable(command) == expected
