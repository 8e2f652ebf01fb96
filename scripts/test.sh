#!/usr/bin/env bash
# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
# The whole test suite. Sets up ./.venv on first use. Extra arguments go to pytest.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
cd "$ROOT"
exec python -m pytest -p no:cacheprovider "$@"
