# Sourced by run.sh and test.sh: create .venv and install the pinned requirements once,
# again whenever requirements.txt changes.
VENV="${VENV:-$PWD/.venv}"
ensure_venv() {
  local stamp="$VENV/.requirements.sha256"
  local wanted
  wanted="$(sha256sum requirements.txt | cut -d' ' -f1)"
  if [ -x "$VENV/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$wanted" ]; then
    return 0
  fi
  echo "setting up $VENV from requirements.txt (first run only, about a minute) ..." >&2
  if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV" || { echo "error: could not create a virtual environment with python3 -m venv" >&2; exit 1; }
  fi
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements.txt >&2 \
    || { echo "error: pip could not install requirements.txt into $VENV" >&2; exit 1; }
  echo "$wanted" > "$stamp"
}
