#!/usr/bin/env bash
# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
# The main job: starts solver_node and stability_node, plays the bundled swing-sequence bag into
# them, records their outputs, prints the per-phase table and writes the plots (out/pipeline/);
# then closes the loop with gripper_sim + manipulation_node: a 30 N grasp and orientation goals
# (goal against achieved, manipulation.png).
# Sets up ./.venv on first use. Extra arguments go to `python -m softfinger_ros.tools.demo`
# (--bag BAG for your own bag, --out DIR, --params-file YAML, --rate R, --no-manipulation; see --help).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
cd "$ROOT"
exec python -m softfinger_ros.tools.demo "$@"
