#!/usr/bin/env bash
# A crank/piston dynamics node in the loop: examples/crank_piston/crank_piston.py (rclpy, a
# single-cylinder crank train with flywheel inertia and a load torque) publishes the cylinder
# pressure and piston kinematics of its own crank motion to ringpack-node in lockstep and
# puts the node's ring friction (ringpack/piston_forces) back into its torque balance.
# Needs the real ROS 2 of tests/interop/ros2/setup.sh (rclpy, Fast DDS, ringpack_msgs).
#
# Usage: launch-scripts/crank_piston.sh [CYCLES] [-- crank_piston.py options...]
#   e.g. launch-scripts/crank_piston.sh 2 -- --inertia-kg-m2 2.0 --no-feedback
# Environment:
#   RINGPACK_ROS2_ENV  env.sh of the ROS 2 stack (default target/ros2/env.sh)
#   RINGPACK_CONFIG    params file of the node (default config/hd_diesel_baseline.yaml)
#   PRESSURE_CSV       table of cylinder pressure against cycle angle (columns cycle_angle_deg,
#                      cylinder_pressure_pa); default: made once by `ringpack simulate` of
#                      RINGPACK_CONFIG into OUT/table/timeseries.csv
#   OUT                output directory (default out/crank_piston): summary.json (the crank
#                      node's summary), steps.jsonl (one line per step), node.log
#   NODE_ARGS          extra ROS arguments for the node (default "-p solver.cells_per_flank:=6")
#   RINGPACK_NS        namespace of both nodes (default: the root namespace)
#
# Fast DDS stays on loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST); when run as root with
# `unshare`, the job runs in a private network namespace with only `lo` up.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
all_args=("$@")
cycles="${1:-2}"
shift || true
if [[ "${1:-}" == "--" ]]; then shift; fi
crank_args=("$@")
config="${RINGPACK_CONFIG:-$root/config/hd_diesel_baseline.yaml}"
envsh="${RINGPACK_ROS2_ENV:-$root/target/ros2/env.sh}"
out="${OUT:-$root/out/crank_piston}"
ns="${RINGPACK_NS:-}"
bin="$root/target/release"

if [[ ! -f "$envsh" ]]; then
    echo "crank_piston.sh: no ROS 2 stack at $envsh (run tests/interop/ros2/setup.sh)" >&2
    exit 2
fi
if [[ -z "${RINGPACK_CRANK_NETNS:-}" ]]; then
    (cd "$root" && cargo build --release --bin ringpack-node --bin ringpack)
    if [[ "$(id -u)" == 0 ]] && command -v unshare >/dev/null && command -v ip >/dev/null; then
        export RINGPACK_CRANK_NETNS=1
        exec unshare -n "$0" "${all_args[@]}"
    fi
elif [[ "$RINGPACK_CRANK_NETNS" == 1 ]]; then
    ip link set lo up
fi

mkdir -p "$out"
table="${PRESSURE_CSV:-$out/table/timeseries.csv}"
if [[ ! -f "$table" ]]; then
    "$bin/ringpack" simulate --config "$config" --cycles 1 --cells 6 \
        -p output.output_interval_deg=1.0 --out "$out/table" >/dev/null
fi

# colcon's setup scripts read unset variables.
set +u
# shellcheck disable=SC1090
. "$envsh"
set -u
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
ns_args=()
if [[ -n "$ns" ]]; then ns_args=(-r "__ns:=$ns"); fi
# shellcheck disable=SC2086
"$bin/ringpack-node" --ros-args --params-file "$config" "${ns_args[@]}" \
    ${NODE_ARGS:--p solver.cells_per_flank:=6} >"$out/node.log" 2>&1 &
node_pid=$!
cleanup() { kill -TERM "$node_pid" 2>/dev/null || true; }
trap cleanup EXIT

set +e
python "$root/examples/crank_piston/crank_piston.py" --pressure-csv "$table" --cycles "$cycles" \
    --ns "$ns" --log "$out/steps.jsonl" "${crank_args[@]}" >"$out/summary.json"
crank_rc=$?
set -e
kill -INT "$node_pid" 2>/dev/null || true
node_rc=0
wait "$node_pid" || node_rc=$?
trap - EXIT
cat "$out/summary.json"
if [[ $crank_rc -ne 0 || $node_rc -ne 0 ]]; then
    echo "crank_piston.sh: FAILED (crank node exit $crank_rc, node exit $node_rc; $out/node.log)" >&2
    exit 1
fi
