"""A single-cylinder crank train in the loop with ringpack-node (rclpy, ringpack_msgs).

State: crank angle theta (rad, 0 = TDC at the start of intake, unwrapped) and crank speed
omega (rad/s). One rigid crankshaft with flywheel inertia J; the reciprocating and rod masses
are left out (their torque averages to zero over a revolution and does no net work), so the
torque balance is

    J domega/dt = T_gas + T_friction - T_load
    T_gas      = (p_cyl - p_crankcase) * A * dx/dtheta
    T_friction = -F_ring * dx/dtheta

with x the piston displacement from TDC towards the crankshaft (slider-crank with zero pin
offset: x = r + l - r cos(theta) - sqrt(l^2 - r^2 sin^2(theta))), A the bore area, p_cyl from a
table of cylinder pressure against cycle angle (a `ringpack simulate` timeseries.csv: columns
`cycle_angle_deg`, `cylinder_pressure_pa`), and F_ring the node's
`ringpack/piston_forces.ring_friction` (N, positive towards the head) for the current sample.

Lockstep: at each step k the node publishes CylinderPressure and PistonKinematics (stamp
t_k = epoch + k dt) and waits for the node's PistonForces of that stamp; then it advances
with the torque of sample k held over the step:

    omega_{k+1} = omega_k + dt / J * T_k,    theta_{k+1} = theta_k + dt (omega_k + omega_{k+1}) / 2

so that the kinetic energy changes by exactly the work of the held torque,
J (omega_{k+1}^2 - omega_k^2) / 2 = T_k (theta_{k+1} - theta_k), and the friction work
W_f = sum_k T_friction,k (theta_{k+1} - theta_k) is what the friction takes out of the
flywheel. With --no-feedback the friction is received but left out of the balance.

Writes one JSON line per step to --log (k, theta, omega, the torques and the works) and prints
a JSON summary.
"""

import argparse
import csv
import json
import math
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
from diagnostic_msgs.msg import DiagnosticArray
import ringpack_msgs.msg as rp

EPOCH_S = 1000  # stamp of t = 0, s (as engine-cycle-publisher's default)


class Pressure:
    """Cylinder pressure against cycle angle, linear between the table's points, 720-deg
    periodic."""

    def __init__(self, path):
        rows = {}
        with open(path) as f:
            for r in csv.DictReader(f):
                rows[float(r["cycle_angle_deg"]) % 720.0] = float(r["cylinder_pressure_pa"])
        self.deg = sorted(rows)
        self.pa = [rows[d] for d in self.deg]
        if len(self.deg) < 2:
            raise SystemExit(f"crank_piston.py: {path}: fewer than two pressure points")

    def __call__(self, theta):
        d = math.degrees(theta) % 720.0
        n = len(self.deg)
        # The interval [deg[i], deg[i + 1]) holding d, wrapping past the last point.
        lo, hi = 0, n
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if self.deg[mid] <= d:
                lo = mid
            else:
                hi = mid
        if d < self.deg[0]:
            lo = n - 1
        i, j = lo, (lo + 1) % n
        d0, d1 = self.deg[i], self.deg[j]
        span = (d1 - d0) % 720.0
        w = ((d - d0) % 720.0) / span if span > 0 else 0.0
        return self.pa[i] + w * (self.pa[j] - self.pa[i])


def kinematics(theta, omega, r, l):
    """Piston displacement from TDC (towards the crank), dx/dtheta, d2x/dtheta2."""
    s, c = math.sin(theta), math.cos(theta)
    q = math.sqrt(l * l - r * r * s * s)
    x = r + l - r * c - q
    dx = r * s + r * r * s * c / q
    d2x = r * c + r * r * (c * c - s * s) / q + r ** 4 * s * s * c * c / q ** 3
    return x, dx, d2x


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pressure-csv", required=True)
    ap.add_argument("--bore-m", type=float, default=0.140)
    ap.add_argument("--stroke-m", type=float, default=0.169)
    ap.add_argument("--rod-length-m", type=float, default=0.262)
    ap.add_argument("--crankcase-pressure-pa", type=float, default=1.0e5)
    ap.add_argument("--inertia-kg-m2", type=float, default=5.0,
                    help="flywheel and crankshaft inertia (HD diesel flywheels: a few kg m^2)")
    ap.add_argument("--speed-rpm", type=float, default=1800.0, help="initial crank speed")
    ap.add_argument("--load-torque-nm", type=float, default=None,
                    help="constant load torque; default: the cycle-mean gas torque of the "
                         "table (steady speed without friction)")
    ap.add_argument("--step-deg", type=float, default=5.0,
                    help="crank angle of one step at the initial speed")
    ap.add_argument("--cycles", type=float, default=2.0)
    ap.add_argument("--no-feedback", action="store_true",
                    help="leave the ring friction out of the torque balance")
    ap.add_argument("--ns", default="")
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--log", default=None, help="file for one JSON line per step")
    a = ap.parse_args()

    r, l = a.stroke_m / 2.0, a.rod_length_m
    area = math.pi * a.bore_m ** 2 / 4.0
    p = Pressure(a.pressure_csv)
    if a.load_torque_nm is None:
        # Mean gas torque over a cycle: the indicated work over 4 pi.
        n = 7200
        w = sum((p(4 * math.pi * (i + 0.5) / n) - a.crankcase_pressure_pa) * area
                * kinematics(4 * math.pi * (i + 0.5) / n, 0.0, r, l)[1] for i in range(n))
        a.load_torque_nm = w / n
    omega0 = a.speed_rpm * math.pi / 30.0
    dt_ns = round(math.radians(a.step_deg) / omega0 * 1e9)
    dt = dt_ns * 1e-9
    steps = round(a.cycles * 720.0 / a.step_deg)

    rclpy.init()
    node = rclpy.create_node("crank_piston")
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE,
                     history=HistoryPolicy.KEEP_LAST, depth=100)
    pub_p = node.create_publisher(rp.CylinderPressure, f"{a.ns}/engine/cylinder_pressure", qos)
    pub_k = node.create_publisher(rp.PistonKinematics, f"{a.ns}/engine/piston_kinematics", qos)
    forces = {}

    def on_forces(m):
        forces[(m.header.stamp.sec, m.header.stamp.nanosec)] = m

    sub = node.create_subscription(rp.PistonForces, f"{a.ns}/ringpack/piston_forces", on_forces, qos)

    def spin_until(cond, what):
        end = time.monotonic() + a.timeout
        while not cond():
            if time.monotonic() > end:
                raise SystemExit(f"crank_piston.py: timed out waiting for {what}")
            rclpy.spin_once(node, timeout_sec=0.05)

    # Created last: once the node's 1 Hz /diagnostics status reaches this reader, the node
    # has matched the readers announced before it, so no output of the first step is lost.
    diags = []
    node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, qos)
    spin_until(lambda: pub_p.get_subscription_count() >= 1 and pub_k.get_subscription_count() >= 1
               and sub.get_publisher_count() >= 1 and diags, "ringpack-node")

    log = open(a.log, "w") if a.log else None
    theta, omega = 0.0, omega0
    w_gas = w_fric = w_load = 0.0
    fric_energy_node = 0.0  # the node's friction power integrated over the steps, J
    for k in range(steps + 1):
        ns = EPOCH_S * 1_000_000_000 + k * dt_ns
        stamp = (ns // 1_000_000_000, ns % 1_000_000_000)
        x, dx, d2x = kinematics(theta, omega, r, l)
        pc = p(theta)
        m = rp.CylinderPressure()
        m.header.stamp.sec, m.header.stamp.nanosec = stamp
        m.crank_angle, m.pressure = theta, pc
        pub_p.publish(m)
        t_gas = (pc - a.crankcase_pressure_pa) * area * dx
        alpha = (t_gas - a.load_torque_nm) / a.inertia_kg_m2  # friction left out: unknown yet
        k_msg = rp.PistonKinematics()
        k_msg.header.stamp.sec, k_msg.header.stamp.nanosec = stamp
        k_msg.crank_angle, k_msg.engine_speed, k_msg.position = theta, omega, x
        # Positive towards the head: minus the rates of x.
        k_msg.velocity = -dx * omega
        k_msg.acceleration = -(d2x * omega * omega + dx * alpha)
        pub_k.publish(k_msg)
        spin_until(lambda: stamp in forces, f"the node's piston_forces of step {k}")
        f = forces.pop(stamp)
        if k == steps:
            break
        t_fric = -f.ring_friction * dx
        torque = t_gas - a.load_torque_nm + (0.0 if a.no_feedback else t_fric)
        omega1 = omega + dt / a.inertia_kg_m2 * torque
        dtheta = dt * (omega + omega1) / 2.0
        w_gas += t_gas * dtheta
        w_load -= a.load_torque_nm * dtheta
        w_fric += t_fric * dtheta
        fric_energy_node -= f.ring_friction_power * dt
        if log:
            log.write(json.dumps({"k": k, "theta": theta, "omega": omega, "t_gas": t_gas,
                                  "t_fric": t_fric, "ring_friction": f.ring_friction,
                                  "ring_friction_power": f.ring_friction_power}) + "\n")
        theta, omega = theta + dtheta, omega1

    summary = {
        "steps": steps, "dt_s": dt, "inertia_kg_m2": a.inertia_kg_m2,
        "load_torque_nm": a.load_torque_nm, "feedback": not a.no_feedback,
        "omega0": omega0, "omega_end": omega, "theta_end": theta,
        "gas_work_j": w_gas, "load_work_j": w_load, "friction_work_j": w_fric,
        "node_friction_energy_j": fric_energy_node,
        "kinetic_energy_change_j": 0.5 * a.inertia_kg_m2 * (omega ** 2 - omega0 ** 2),
        "gas_torque_end_nm": (p(theta) - a.crankcase_pressure_pa) * area * kinematics(theta, omega, r, l)[1],
    }
    print(json.dumps(summary))
    if log:
        log.close()
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
