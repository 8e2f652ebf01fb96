#!/usr/bin/env bash
# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
# Creates ./.venv (Python 3.11) with the pinned requirements if missing or out of date, and
# builds the interface package softfinger_msgs/ and tf2_msgs/msg/TFMessage (not a wheel) into it
# (scripts/build_msgs.sh, skipped when up to date). Sourced by demo.sh and test.sh; a machine with apt-installed ROS 2 Jazzy can use
# colcon instead (docs/nodes.md).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${SOFTFINGER_VENV:-$ROOT/.venv}"
PY="${PYTHON:-python3.11}"
command -v "$PY" >/dev/null 2>&1 || PY=python3
if [ ! -x "$VENV/bin/python" ]; then
  echo "[setup] creating $VENV with $("$PY" --version)" >&2
  "$PY" -m venv "$VENV"
fi
STAMP="$VENV/.requirements.sha256"
WANT="$(sha256sum "$ROOT/requirements.txt" | cut -d' ' -f1)"
if [ "$(cat "$STAMP" 2>/dev/null)" != "$WANT" ]; then
  echo "[setup] installing pinned requirements into $VENV" >&2
  "$VENV/bin/python" -m pip install --disable-pip-version-check -q --upgrade pip >&2
  "$VENV/bin/python" -m pip install --disable-pip-version-check -q -r "$ROOT/requirements.txt" >&2
  "$VENV/bin/python" -m pip install --disable-pip-version-check -q --no-deps --no-build-isolation -e "$ROOT" >&2
  echo "$WANT" > "$STAMP"
fi
bash "$ROOT/scripts/build_msgs.sh" "$VENV"
export PATH="$VENV/bin:$PATH"
export MPLBACKEND="${MPLBACKEND:-Agg}"
