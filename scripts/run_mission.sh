#!/usr/bin/env bash
# `make run`: the main job. Runs the launch-less bringup (every node its own process, the paper's
# 3-cycle mission) into runs/<timestamp>. Extra arguments go to bringup (e.g. --cycles 1).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
set +u
# shellcheck disable=SC1091
. ./env.sh
set -u
exec ros2 run bore_bringup bringup --out "runs/$(date +%Y%m%d-%H%M%S)" "$@"
