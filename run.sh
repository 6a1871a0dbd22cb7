#!/usr/bin/env bash
# Main command: run the paper's baseline scenario (in-process for now) and write results.
#   ./run.sh                       baseline scenario -> out/baseline/
#   ./run.sh --paper --out DIR     all Section 4 scenarios + DIR/report.md
#   ./run.sh --in-process --scenario FILE --out DIR
#   ./run.sh --sensitivity         how much the paper's open modelling choices matter
#   ./run.sh --help                every option
set -euo pipefail
cd "$(dirname "$0")"
source scripts/venv.sh
ensure_venv
PYTHONPATH="$PWD/src/adaptive_force_control${PYTHONPATH:+:$PYTHONPATH}" exec "$VENV/bin/python" -m adaptive_force_control.cli "$@"
