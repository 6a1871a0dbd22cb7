"""Find a robot description (URDF text) by file path or package:// address."""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE_SCHEME = "package://"
EXAMPLE_ROBOT_DATA = "example-robot-data"
OWN_PACKAGE = "adaptive_force_control"
#: this package's share/ content in a source tree (colcon installs robots/ into share/adaptive_force_control)
_SOURCE_SHARE = Path(__file__).resolve().parents[2]


def _example_robot_data_shares() -> list[Path]:
    """Where the example-robot-data wheel puts its share/ folder: cmeel.prefix/ next to the Python packages."""
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    site_folders = [Path(entry) for entry in sys.path if entry.endswith("site-packages")]
    site_folders.append(Path(sys.prefix) / "lib" / version / "site-packages")
    shares: list[Path] = []
    for folder in site_folders:
        share = folder / "cmeel.prefix" / "share" / EXAMPLE_ROBOT_DATA
        if share not in shares:
            shares.append(share)
    return shares


def package_share_candidates(package: str) -> list[Path]:
    """The share/<package> folders a package:// address may point into, in search order."""
    prefixes = [entry for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if entry]
    candidates = [Path(prefix) / "share" / package for prefix in prefixes]
    if package == EXAMPLE_ROBOT_DATA:
        candidates += _example_robot_data_shares()
    if package == OWN_PACKAGE:
        candidates.append(_SOURCE_SHARE)
    return candidates


def read_robot_description(location: str) -> str:
    """The URDF text at ``location``: a file path, or package://<package>/<path inside its share folder>.

    package:// is resolved in share/<package> of every AMENT_PREFIX_PATH entry and, for
    example-robot-data, in the installed Python wheel; for this package, also in its source tree.
    Raises FileNotFoundError naming every place looked at.
    """
    if not location.startswith(PACKAGE_SCHEME):
        path = Path(location).expanduser()
        if not path.is_file():
            raise FileNotFoundError(f"robot description {location!r}: no such file ({path.resolve()})")
        return path.read_text()
    package, _, relative = location[len(PACKAGE_SCHEME) :].partition("/")
    if not package or not relative:
        raise FileNotFoundError(f"robot description {location!r}: expected package://<package>/<path>")
    tried = [share / relative for share in package_share_candidates(package)]
    for path in tried:
        if path.is_file():
            return path.read_text()
    looked = "\n  ".join(str(path) for path in tried) or "(nowhere: AMENT_PREFIX_PATH is empty)"
    raise FileNotFoundError(f"robot description {location!r} not found; looked in:\n  {looked}")
