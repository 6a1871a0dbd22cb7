#!/usr/bin/env bash
# Test command: lint and the whole test suite. Options are passed on to pytest,
# e.g. ./test.sh -k plant -x
set -euo pipefail
cd "$(dirname "$0")"
source scripts/venv.sh
ensure_venv
echo "ruff check ..."
"$VENV/bin/ruff" check src tests benchmarks
exec "$VENV/bin/python" -m pytest "$@"
