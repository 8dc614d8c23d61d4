#!/usr/bin/env bash
# Records every ringpack topic with `ros2 bag record`, for users with a ROS 2 installation.
#
# Usage: launch-scripts/record.sh [NAMESPACE [OUTPUT_DIR]]     e.g. record.sh /cyl3 bags/cyl3
#
# `ros2 bag` needs the message types: build the interface package first (see msg/README.md):
#   mkdir -p ~/ws/src && ln -s "$PWD/msg" ~/ws/src/ringpack_msgs
#   cd ~/ws && colcon build --packages-select ringpack_msgs && source install/setup.bash
# Run it with the same ROS_DOMAIN_ID as the node (and ROS_LOCALHOST_ONLY=1 or
# ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: the node only talks on 127.0.0.1 by default).
set -euo pipefail

if ! command -v ros2 >/dev/null 2>&1; then
    cat >&2 <<'MSG'
record.sh: `ros2` was not found. This script needs a ROS 2 installation (Humble or newer) with
its environment sourced (`source /opt/ros/<distro>/setup.bash`) and the ringpack_msgs package
built (see msg/README.md). The node itself does not need ROS: launch-scripts/cosim.sh runs a
co-simulation with cargo alone.
MSG
    exit 1
fi

ns="${1:-}"
ns="${ns%/}"
out="${2:-ringpack_$(date +%Y%m%d_%H%M%S)}"
topics=(
    "$ns/engine/cylinder_pressure"
    "$ns/engine/piston_kinematics"
    "$ns/ringpack/ring_states"
    "$ns/ringpack/land_pressures"
    "$ns/ringpack/blowby"
    "$ns/ringpack/oil_flows"
    "$ns/ringpack/flank_profiles"
    "$ns/ringpack/piston_forces"
    "/diagnostics"
)
export ROS_LOCALHOST_ONLY="${ROS_LOCALHOST_ONLY:-1}"
echo "record.sh: recording ${#topics[@]} topics into $out (Ctrl-C to stop)"
exec ros2 bag record -o "$out" "${topics[@]}"
