#!/usr/bin/env bash
# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
# The whole test suite. Sets up ./.venv on first use. Extra arguments go to pytest.
# It runs on SOFTFINGER_TEST_WORKERS parallel workers (pytest-xdist; default 3), each in its own
# ROS domain and temporary directory (test/conftest.py); `-n 0` among the arguments runs it in
# this one process. The tests marked serial run after the others, alone (docs/benchmarks.md).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
cd "$ROOT"
# the package's bytecode once, for every process of the suite (hundreds start the nodes and
# tools): the editable install runs from the sources, so with PYTHONDONTWRITEBYTECODE set each
# process would compile them again (about 0.1-0.2 s of CPU per start)
python -m compileall -q softfinger_ros >/dev/null
exec python -m pytest -p no:cacheprovider -n "${SOFTFINGER_TEST_WORKERS:-3}" "$@"
