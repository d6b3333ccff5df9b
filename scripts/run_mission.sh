#!/usr/bin/env bash
# `make run`: the main job. Runs the launch-less bringup (every node its own process, the paper's
# 3-cycle mission) into runs/<timestamp>. Extra arguments go to bringup (e.g. --cycles 1).
# Until the bringup is built, it starts the small config_check node instead and says so.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
set +u
# shellcheck disable=SC1091
. ./env.sh
set -u
out="runs/$(date +%Y%m%d-%H%M%S)"

if [[ -x ros2_ws/install/bore_sim/lib/bore_sim/bringup ]]; then
    exec ros2 run bore_sim bringup --out "$out" "$@"
fi
if [[ -x scripts/bringup ]]; then
    exec scripts/bringup --out "$out" "$@"
fi

echo "run: the bringup is not built yet; starting the config_check node instead (ros2 run bore_control config_check)"
ros2 run bore_control config_check &
node=$!
# (a background job of a script ignores SIGINT, so stop the node with SIGTERM, which rclpy also handles)
trap 'kill -TERM $node 2>/dev/null || true; wait $node 2>/dev/null || true' EXIT
ros2 topic echo /bore/config std_msgs/msg/String --once --full-length
