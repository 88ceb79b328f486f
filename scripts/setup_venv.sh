#!/usr/bin/env bash
# Creates .venv: torch + torchvision first (pip takes them from local wheel files), then the
# build requirements and the runtime/test requirements. Idempotent through a stamp that
# records the hash of the requirement files.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=.venv
STAMP=.stamps/venv
want=$(cat requirements/*.txt scripts/setup_venv.sh | sha256sum | cut -c1-16)
if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ] && [ -x "$VENV/bin/python" ]; then
  echo "[setup] venv up to date"
  exit 0
fi
PY=${PYTHON:-python3}
[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
PIP="$VENV/bin/pip --disable-pip-version-check -q"
echo "[setup] venv: torch (local wheels; first time takes a few minutes)"
$PIP install torch==2.14.1 torchvision==0.29.1
echo "[setup] venv: build and runtime requirements"
$PIP install -r requirements/build.txt -r requirements/runtime.txt -r requirements/test.txt
$PIP install -r requirements/franka.txt  # franky + franky-sim (docs/franka.md)
mkdir -p .stamps
echo "$want" > "$STAMP"
