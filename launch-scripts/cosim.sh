#!/usr/bin/env bash
# Co-simulation on loopback: the scripted engine-cycle publisher drives ringpack-node in
# lockstep over DDS on the default HD diesel configuration, then the node prints its run
# summary. Needs only cargo (no ROS installation).
#
# Usage: launch-scripts/cosim.sh [--record DIR] [CYCLES [RESOLUTION_DEG]]
#   --record DIR      the node records every input and output into the rosbag2 (MCAP)
#                     directory DIR (-p node.record_path:=DIR; DIR must not exist or be empty)
# Environment:
#   RINGPACK_CONFIG   params file (default config/hd_diesel_baseline.yaml)
#   ROS_DOMAIN_ID     DDS domain (default 42)
#   NODE_ARGS         extra ROS arguments for the node, e.g. "-p solver.cells_per_flank:=20"
#   PUB_ARGS          extra arguments for the publisher, e.g. "--speed-rpm 1200"
#
# DDS stays on 127.0.0.1 (ROS_LOCALHOST_ONLY=1; the node's default anyway). When run as root
# with `unshare` available, the whole job runs in a private network namespace with only `lo`
# up, so no discovery packet can reach a real network card.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
all_args=("$@")
record=""
if [[ "${1:-}" == "--record" ]]; then
    record="${2:?cosim.sh: --record needs a directory}"
    shift 2
fi
cycles="${1:-2}"
res="${2:-0.5}"
config="${RINGPACK_CONFIG:-$root/config/hd_diesel_baseline.yaml}"

if [[ -z "${RINGPACK_COSIM_NETNS:-}" && "$(id -u)" == 0 ]] && command -v unshare >/dev/null \
    && command -v ip >/dev/null; then
    # Build outside the namespace (cargo may need the network to fetch crates).
    (cd "$root" && cargo build --release --bin ringpack-node --bin engine-cycle-publisher)
    export RINGPACK_COSIM_NETNS=1
    exec unshare -n "$0" "${all_args[@]}"
fi
if [[ -n "${RINGPACK_COSIM_NETNS:-}" ]]; then
    ip link set lo up
else
    (cd "$root" && cargo build --release --bin ringpack-node --bin engine-cycle-publisher)
fi

export ROS_LOCALHOST_ONLY=1
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
bin="$root/target/release"
log="$(mktemp -t ringpack-node.XXXXXX.log)"

record_args=()
if [[ -n "$record" ]]; then
    record_args=(-p "node.record_path:=$record")
fi
# shellcheck disable=SC2086
"$bin/ringpack-node" --ros-args --params-file "$config" "${record_args[@]}" ${NODE_ARGS:-} \
    >"$log" 2>&1 &
node_pid=$!
cleanup() { kill -TERM "$node_pid" 2>/dev/null || true; }
trap cleanup EXIT

echo "cosim: $cycles cycle(s) every $res deg, $config, domain $ROS_DOMAIN_ID"
set +e
# shellcheck disable=SC2086
"$bin/engine-cycle-publisher" --config "$config" --cycles "$cycles" --resolution-deg "$res" \
    --pace lockstep --discovery-timeout-s 30 ${PUB_ARGS:-}
pub_rc=$?
set -e

kill -INT "$node_pid" 2>/dev/null || true
node_rc=0
wait "$node_pid" || node_rc=$?
trap - EXIT
echo
cat "$log"
rm -f "$log"
if [[ $pub_rc -ne 0 || $node_rc -ne 0 ]]; then
    echo "cosim: FAILED (publisher exit $pub_rc, node exit $node_rc)" >&2
    exit 1
fi
echo "cosim: OK"
