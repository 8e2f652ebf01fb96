#!/usr/bin/env bash
# The whole test suite. Sets up ./.venv on first use. Extra arguments go to pytest.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
cd "$ROOT"
exec python -m pytest -p no:cacheprovider "$@"
