#!/usr/bin/env bash
# Co-simulation on loopback: the scripted engine-cycle publisher drives ringpack-node in
# lockstep over DDS on the default HD diesel configuration; the node's log, its run summary
# and a recording of every topic are kept in an output directory.
#
# Usage: launch-scripts/cosim.sh [--out DIR] [--record DIR | --no-record] [CYCLES [RESOLUTION_DEG]]
#   CYCLES            720-deg cycles, a positive integer (default 2)
#   RESOLUTION_DEG    crank-angle interval between input samples (default 0.5)
#   --out DIR         output directory (default out/cosim-<date>-<time>); it receives
#                     node.log (the node's whole log), summary.txt (its run summary) and
#                     recording/ (rosbag2 MCAP of every input and output topic)
#   --record DIR      record into DIR instead of <out>/recording (must not exist or be empty)
#   --no-record       no recording
# Environment:
#   RINGPACK_CONFIG   params file (default config/hd_diesel_baseline.yaml)
#   ROS_DOMAIN_ID     DDS domain (default 42)
#   NODE_ARGS         extra ROS arguments for the node, e.g. "-p solver.cells_per_flank:=20"
#   PUB_ARGS          extra arguments for the publisher, e.g. "--speed-rpm 1200"
#
# DDS stays on 127.0.0.1 (ROS_LOCALHOST_ONLY=1; the node's default anyway). Where a private
# network namespace can be made (root with CAP_SYS_ADMIN and `unshare`), the whole job runs in
# one with only `lo` up, so no discovery packet can reach a real network card; elsewhere (a
# container without CAP_SYS_ADMIN, a normal user) it runs on the host's loopback and says so.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
all_args=("$@")
out=""
record=""
no_record=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --out) out="${2:?cosim.sh: --out needs a directory}"; shift 2 ;;
        --record) record="${2:?cosim.sh: --record needs a directory}"; shift 2 ;;
        --no-record) no_record=1; shift ;;
        -h|--help) sed -n '2,23p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        --*) echo "cosim.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
        *) break ;;
    esac
done
cycles="${1:-2}"
res="${2:-0.5}"
if ! [[ "$cycles" =~ ^[0-9]+$ ]] || [[ "$cycles" -lt 1 ]]; then
    echo "cosim.sh: CYCLES must be a positive integer, got '$cycles'" >&2
    exit 2
fi
config="${RINGPACK_CONFIG:-$root/config/hd_diesel_baseline.yaml}"

if [[ -z "${RINGPACK_COSIM_NETNS:-}" ]]; then
    # Build outside the namespace (cargo may need the network to fetch crates).
    (cd "$root" && cargo build --release --bin ringpack-node --bin engine-cycle-publisher)
    if command -v unshare >/dev/null && command -v ip >/dev/null \
        && unshare -n true 2>/dev/null; then
        export RINGPACK_COSIM_NETNS=1
        # The output directory is named once, outside, so that both shells agree.
        export RINGPACK_COSIM_OUT="${out:-$root/out/cosim-$(date +%Y%m%d-%H%M%S)}"
        exec unshare -n "$0" "${all_args[@]}"
    fi
    echo "cosim: no private network namespace here (unshare -n is not permitted);" \
        "running on the host's loopback: the node and the publisher bind 127.0.0.1 only"
elif [[ "$RINGPACK_COSIM_NETNS" == 1 ]]; then
    ip link set lo up
fi
out="${RINGPACK_COSIM_OUT:-${out:-$root/out/cosim-$(date +%Y%m%d-%H%M%S)}}"
mkdir -p "$out"
out="$(cd "$out" && pwd)"

export ROS_LOCALHOST_ONLY=1
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
bin="$root/target/release"
log="$out/node.log"

record_args=()
if [[ -z "$no_record" ]]; then
    record_args=(-p "node.record_path:=${record:-$out/recording}")
fi
# shellcheck disable=SC2086
"$bin/ringpack-node" --ros-args --params-file "$config" "${record_args[@]}" ${NODE_ARGS:-} \
    >"$log" 2>&1 &
node_pid=$!
pub_pid=""
cleanup() {
    kill -TERM "$node_pid" 2>/dev/null || true
    [[ -n "$pub_pid" ]] && kill -TERM "$pub_pid" 2>/dev/null || true
}
trap cleanup EXIT

echo "cosim: $cycles cycle(s) every $res deg, $config, domain $ROS_DOMAIN_ID"
# shellcheck disable=SC2086
"$bin/engine-cycle-publisher" --config "$config" --cycles "$cycles" --resolution-deg "$res" \
    --pace lockstep --discovery-timeout-s 30 ${PUB_ARGS:-} &
pub_pid=$!
# A node that exits (a bad NODE_ARGS, a config error) stops the publisher at once, instead
# of letting it wait for a subscriber that will never come.
node_died=""
while kill -0 "$pub_pid" 2>/dev/null; do
    if ! kill -0 "$node_pid" 2>/dev/null; then
        node_died=1
        kill -TERM "$pub_pid" 2>/dev/null || true
        break
    fi
    sleep 0.2
done
pub_rc=0
wait "$pub_pid" || pub_rc=$?
pub_pid=""

node_rc=0
if [[ -z "$node_died" ]]; then
    kill -INT "$node_pid" 2>/dev/null || true
fi
wait "$node_pid" || node_rc=$?
trap - EXIT
echo
cat "$log"
sed -n '/^ringpack-node .* summary:/,$p' "$log" >"$out/summary.txt"
[[ -s "$out/summary.txt" ]] || rm -f "$out/summary.txt"
if [[ -n "$node_died" ]]; then
    echo "cosim: FAILED: the node exited (code $node_rc) before the publisher finished;" \
        "its log is above and in $log" >&2
    exit 1
fi
if [[ $pub_rc -ne 0 || $node_rc -ne 0 ]]; then
    echo "cosim: FAILED (publisher exit $pub_rc, node exit $node_rc); node log: $log" >&2
    exit 1
fi
echo "cosim: OK; results in $out"
echo "  node.log      the node's log, with its run summary (also in summary.txt)"
if [[ -z "$no_record" ]]; then
    echo "  recording     ${record:-$out/recording} (rosbag2, MCAP); figures:" \
        "ringpack plot --input ${record:-$out/recording} --out $out/figures"
fi
