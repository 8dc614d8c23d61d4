"""rclpy drives ringpack-node in lockstep and checks its outputs against a reference run.

Run by tests/ros2_rclpy.rs inside a private network namespace, with the ROS 2 venv of
tests/interop/ros2/setup.sh sourced. Reads REFERENCE (JSON written by the test from the bag of a
run driven by engine-cycle-publisher): the node's inputs and outputs there, each message as the
hex of its serialized bytes. Publishes the same inputs as typed ringpack_msgs messages (the
colcon-built Python types), sample by sample: sample k + 1 only once the node's
ringpack/piston_forces (its last output of a sample) for sample k arrived. Subscribes to every
output, /diagnostics and /rosout.

Every output received must be bitwise equal to the reference's: both are deserialized by rclpy
and every field compared by its bits (floats as IEEE-754 bit patterns), so that only the CDR
padding bytes between fields, whose value CDR leaves open, do not count; the count of messages
whose raw bytes are equal too is reported. Prints one JSON line of counts; exits 1 on any difference.
"""

import argparse
import array
import json
import struct
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
from rclpy.serialization import deserialize_message

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Log
import ringpack_msgs.msg as rp

OUTPUTS = {
    "ringpack/ring_states": rp.RingStates,
    "ringpack/land_pressures": rp.LandPressures,
    "ringpack/blowby": rp.GasFlows,
    "ringpack/oil_flows": rp.OilFlows,
    "ringpack/flank_profiles": rp.FlankProfiles,
    "ringpack/piston_forces": rp.PistonForces,
}


def canonical(m, path=""):
    """The message as (field path, bytes) pairs: floats as their IEEE bits, arrays as their
    bytes, so that equality is bitwise equality of every field (and padding between fields,
    which CDR leaves unspecified, does not count)."""
    out = []
    if hasattr(m, "get_fields_and_field_types"):
        for f in m.get_fields_and_field_types():
            out += canonical(getattr(m, f), f"{path}.{f}")
    elif isinstance(m, float):
        out.append((path, struct.pack("<d", m)))
    elif isinstance(m, array.array):
        out.append((path, m.typecode.encode() + m.tobytes()))
    elif isinstance(m, (list, tuple)):
        out.append((path + "#", str(len(m)).encode()))
        for i, x in enumerate(m):
            out += canonical(x, f"{path}[{i}]")
    elif hasattr(m, "tobytes"):  # numpy arrays (fixed-size)
        out.append((path, str(m.dtype).encode() + m.tobytes()))
    else:
        out.append((path, repr(m).encode()))
    return out


def first_difference(have, want):
    for (p, x), (q, y) in zip(have, want):
        if p != q or x != y:
            return f"{p}: {x.hex()} received, {y.hex()} in the reference"
    return f"{len(have)} fields received, {len(want)} in the reference"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("reference")
    ap.add_argument("--ns", default="")
    ap.add_argument("--timeout", type=float, default=30.0)
    a = ap.parse_args()
    with open(a.reference) as f:
        ref = json.load(f)

    def topic(rel):
        return f"{a.ns}/{rel}"

    rclpy.init()
    node = rclpy.create_node("rclpy_driver")
    qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=100,
    )
    pub_p = node.create_publisher(rp.CylinderPressure, topic("engine/cylinder_pressure"), qos)
    pub_k = node.create_publisher(rp.PistonKinematics, topic("engine/piston_kinematics"), qos)
    got = {t: [] for t in OUTPUTS}
    subs = []
    for t, ty in OUTPUTS.items():
        subs.append(
            node.create_subscription(ty, topic(t), lambda b, t=t: got[t].append(b), qos, raw=True)
        )
    diags = []
    subs.append(node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, qos))
    logs = []
    # rcl's /rosout profile for readers: transient local, so a record logged before this
    # reader matched (the node's start) still arrives.
    rosout_qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST,
        depth=1000,
    )
    subs.append(node.create_subscription(Log, "/rosout", logs.append, rosout_qos))

    def spin_until(cond, what):
        end = time.monotonic() + a.timeout
        while not cond():
            if time.monotonic() > end:
                raise SystemExit(f"drive.py: timed out waiting for {what}")
            rclpy.spin_once(node, timeout_sec=0.05)

    spin_until(
        lambda: pub_p.get_subscription_count() >= 1
        and pub_k.get_subscription_count() >= 1
        and all(s.get_publisher_count() >= 1 for s in subs[: len(OUTPUTS)]),
        "ringpack-node's subscriptions and publishers to match",
    )
    # The /diagnostics reader was created after the output readers: once the node's 1 Hz
    # status reaches it, the node has matched them too, and no output of sample 0 is lost.
    spin_until(lambda: diags, "ringpack-node's /diagnostics status")
    pressures = [deserialize_message(bytes.fromhex(h), rp.CylinderPressure) for h in ref["pressure"]]
    kinematics = [deserialize_message(bytes.fromhex(h), rp.PistonKinematics) for h in ref["kinematics"]]
    if len(pressures) != len(kinematics) or not pressures:
        raise SystemExit("drive.py: the reference has no paired inputs")
    for k, (p, m) in enumerate(zip(pressures, kinematics)):
        pub_p.publish(p)
        pub_k.publish(m)
        spin_until(lambda: len(got["ringpack/piston_forces"]) > k, f"the outputs of sample {k}")
    # The last sample's other outputs and a heartbeat.
    n_diag = len(diags)
    spin_until(lambda: len(diags) > n_diag, "a /diagnostics message after the run")

    counts = {"samples": len(pressures), "diagnostics": len(diags), "rosout": len(logs)}
    bad = []
    raw_equal = 0
    for t, ty in OUTPUTS.items():
        want = [bytes.fromhex(h) for h in ref["outputs"].get(t, [])]
        have = got[t]
        counts[t] = len(have)
        if len(want) != len(have):
            bad.append(f"{t}: {len(have)} messages received, {len(want)} in the reference")
            continue
        for i, (w, h) in enumerate(zip(want, have)):
            raw_equal += w == h
            cw = canonical(deserialize_message(w, ty))
            ch = canonical(deserialize_message(h, ty))
            if cw != ch:
                bad.append(f"{t}[{i}]: differs from the reference: {first_difference(ch, cw)}")
                break
    counts["raw_equal"] = raw_equal
    stamps = [(d.header.stamp.sec, d.header.stamp.nanosec) for d in diags]
    counts["diagnostics_stamped"] = sum(1 for s in stamps if s != (0, 0))
    counts["rosout_from_node"] = sum(1 for lg in logs if lg.name == ref.get("node_logger", "ringpack"))
    counts["rosout_levels"] = sorted({lg.level for lg in logs})
    counts["rosout_sample"] = [
        {"level": lg.level, "name": lg.name, "msg": lg.msg, "file": lg.file,
         "function": lg.function, "line": lg.line}
        for lg in logs[:3]
    ]
    print(json.dumps(counts))
    node.destroy_node()
    rclpy.shutdown()
    if bad:
        print("\n".join(bad), file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
