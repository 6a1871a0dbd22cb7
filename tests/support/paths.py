"""Where the tests find the project: its root, the shipped scenarios, the paper's baseline."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "config" / "scenarios"
BASELINE = SCENARIOS / "baseline.yaml"
