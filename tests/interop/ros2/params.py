"""rclpy's parameter client against ringpack-node: list, get, set, describe, atomically, events.

Run by tests/ros2_rclpy.rs inside a private network namespace with the ROS 2 venv sourced, while
ringpack-node runs (default config). Every check that fails is printed; exits 1 if any did.
Prints one JSON line with what it saw.
"""

import argparse
import json
import sys
import time

import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rcl_interfaces.msg import ParameterEvent, ParameterType
from rclpy.qos import qos_profile_parameter_events

RES = "rings.top.reservoirs"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--node", default="/ringpack")
    ap.add_argument("--timeout", type=float, default=30.0)
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("rclpy_param_client")
    events = []
    node.create_subscription(
        ParameterEvent, "/parameter_events", events.append, qos_profile_parameter_events
    )
    client = AsyncParameterClient(node, a.node)
    failures = []
    seen = {}

    def check(cond, what):
        if not cond:
            failures.append(what)

    def wait(fut, what):
        end = time.monotonic() + a.timeout
        while not fut.done():
            if time.monotonic() > end:
                raise SystemExit(f"params.py: timed out waiting for {what}")
            rclpy.spin_once(node, timeout_sec=0.05)
        return fut.result()

    end = time.monotonic() + a.timeout
    while not client.services_are_ready():
        if time.monotonic() > end:
            raise SystemExit(f"params.py: the parameter services of {a.node} did not appear")
        rclpy.spin_once(node, timeout_sec=0.1)
    # Wait until our /parameter_events reader matched the node's writer.
    end = time.monotonic() + a.timeout
    while node.count_publishers("/parameter_events") < 2:
        if time.monotonic() > end:
            break
        rclpy.spin_once(node, timeout_sec=0.1)

    # list: prefixes and depth as rcl's.
    r = wait(client.list_parameters([RES], 1), "list_parameters")
    names = sorted(r.result.names)
    seen["list_reservoirs_depth1"] = names
    check(
        names == sorted(f"{RES}.{e}_m" for e in ("bid", "bod", "tid", "tod")),
        f"list_parameters([{RES}], 1) = {names}",
    )
    r = wait(client.list_parameters(["rings.top"], 1), "list_parameters")
    check(not any(n.startswith(RES) for n in r.result.names),
          f"depth 1 under rings.top lists nested names: {r.result.names}")
    check("rings.top.height_m" in r.result.names, f"rings.top depth 1: {r.result.names}")
    r = wait(client.list_parameters(["rings.top"], 2), "list_parameters")
    check(f"{RES}.bod_m" in r.result.names, f"rings.top depth 2 lacks bod_m: {r.result.names}")
    r = wait(client.list_parameters([], 0), "list_parameters")
    all_names = r.result.names
    seen["parameters"] = len(all_names)
    check(len(all_names) > 50 and "use_sim_time" in all_names, f"{len(all_names)} parameters")
    r = wait(client.list_parameters([], 1), "list_parameters")
    check(all("." not in n for n in r.result.names) and "use_sim_time" in r.result.names,
          f"depth 1 without prefixes: {r.result.names}")

    # get
    r = wait(client.get_parameters([f"{RES}.bod_m", "solver.cells_per_flank", "nope"]), "get")
    v = r.values
    check(v[0].type == ParameterType.PARAMETER_DOUBLE and v[0].double_value > 0, f"bod_m {v[0]}")
    check(v[1].type == ParameterType.PARAMETER_INTEGER, f"cells_per_flank {v[1]}")
    check(v[2].type == ParameterType.PARAMETER_NOT_SET, f"unknown name {v[2]}")
    bod0 = v[0].double_value
    seen["bod_m"] = bod0

    # describe
    r = wait(client.describe_parameters([f"{RES}.bod_m", "solver.cells_per_flank"]), "describe")
    d_bod, d_cells = r.descriptors
    seen["describe_bod_m"] = {
        "type": d_bod.type, "read_only": d_bod.read_only, "description": d_bod.description,
        "floating_point_range": [(x.from_value, x.to_value, x.step) for x in d_bod.floating_point_range],
    }
    seen["describe_cells"] = {
        "type": d_cells.type, "read_only": d_cells.read_only, "description": d_cells.description,
        "integer_range": [(x.from_value, x.to_value, x.step) for x in d_cells.integer_range],
    }
    check(d_bod.type == ParameterType.PARAMETER_DOUBLE and not d_bod.read_only,
          f"bod_m descriptor {d_bod}")
    check(len(d_bod.floating_point_range) == 1
          and d_bod.floating_point_range[0].from_value == 0.0
          and d_bod.floating_point_range[0].to_value == 1e-3, f"bod_m range {d_bod}")
    check(" m" in d_bod.description or "(m)" in d_bod.description,
          f"bod_m description has no unit: {d_bod.description!r}")
    check(d_cells.type == ParameterType.PARAMETER_INTEGER and d_cells.read_only,
          f"cells_per_flank descriptor {d_cells}")
    check(len(d_cells.integer_range) == 1, f"cells_per_flank integer_range {d_cells}")
    check("not implemented" not in d_cells.description and d_cells.description,
          f"cells_per_flank description {d_cells.description!r}")

    # set: valid, out of range, read-only
    n_events = len(events)
    r = wait(client.set_parameters([Parameter(f"{RES}.bod_m", value=40.0e-6)]), "set")
    check(r.results[0].successful, f"set bod_m 40e-6: {r.results[0]}")
    r = wait(client.set_parameters([Parameter(f"{RES}.bod_m", value=2.0e-3)]), "set")
    check(not r.results[0].successful, f"set bod_m 2e-3 accepted: {r.results[0]}")
    seen["out_of_range_reason"] = r.results[0].reason
    r = wait(client.set_parameters([Parameter("solver.cells_per_flank", value=9)]), "set")
    check(not r.results[0].successful, f"set cells_per_flank accepted: {r.results[0]}")
    seen["read_only_reason"] = r.results[0].reason
    r = wait(client.get_parameters([f"{RES}.bod_m"]), "get")
    check(r.values[0].double_value == 40.0e-6, f"bod_m after set {r.values[0]}")

    # atomically: all or nothing
    r = wait(client.set_parameters_atomically([
        Parameter(f"{RES}.tod_m", value=30.0e-6), Parameter("solver.cells_per_flank", value=9)
    ]), "set_parameters_atomically")
    check(not r.result.successful, f"atomic set with a read-only key succeeded: {r.result}")
    r = wait(client.get_parameters([f"{RES}.tod_m"]), "get")
    tod_after_failed = r.values[0].double_value
    r = wait(client.set_parameters_atomically([
        Parameter(f"{RES}.tod_m", value=31.0e-6), Parameter(f"{RES}.tid_m", value=32.0e-6)
    ]), "set_parameters_atomically")
    check(r.result.successful, f"atomic set of two reservoirs failed: {r.result}")
    r = wait(client.get_parameters([f"{RES}.tod_m", f"{RES}.tid_m"]), "get")
    check([x.double_value for x in r.values] == [31.0e-6, 32.0e-6], f"after atomic {r.values}")
    check(tod_after_failed != 30.0e-6, "a failed atomic set changed tod_m")

    # /parameter_events: the three successful changes, from this node.
    end = time.monotonic() + 5.0
    want = {f"{RES}.bod_m": 40.0e-6, f"{RES}.tod_m": 31.0e-6, f"{RES}.tid_m": 32.0e-6}
    changed = {}
    while time.monotonic() < end and changed != want:
        rclpy.spin_once(node, timeout_sec=0.05)
        changed = {
            p.name: p.value.double_value
            for e in events[n_events:] if e.node == a.node for p in e.changed_parameters
        }
    seen["parameter_events"] = changed
    check(changed == want, f"/parameter_events changes {changed}, want {want}")

    print(json.dumps(seen))
    node.destroy_node()
    rclpy.shutdown()
    if failures:
        print("\n".join(failures), file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
