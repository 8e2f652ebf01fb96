#!/usr/bin/env bash
# The main job: the swing sequence through the solver; prints a per-phase table, writes PNG plots.
# Sets up ./.venv on first use. Extra arguments go to `python -m softfinger_ros.demo` (see --help).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
cd "$ROOT"
exec python -m softfinger_ros.demo "$@"
