//! ringpack-node against a real ROS 2 (Kilted: rclpy on Fast DDS), each run inside a private
//! network namespace (`unshare -n`, loopback only) so that Fast DDS's discovery never leaves it.
//!
//! Needs the stack of `tests/interop/ros2/setup.sh` (a venv with rclpy and the colcon-built
//! `ringpack_msgs`; `.ci/run` runs it): its `env.sh` is looked for at `RINGPACK_ROS2_ENV`, else
//! `target/ros2/env.sh`. Without it (or without `unshare`), every test prints a loud SKIPPED
//! line and passes, unless `RINGPACK_REQUIRE_ROS2=1` (set by `.ci/run`), which makes it fail.
//!
//! - `rclpy_drives_the_node_bit_identically`: a run driven by `engine-cycle-publisher`
//!   (lockstep) records the node's inputs and outputs; rclpy then publishes the same inputs as
//!   typed `ringpack_msgs` to a fresh node, in lockstep, and every output it receives is
//!   bitwise equal to the first run's; rclpy also receives `/diagnostics` (stamped) and
//!   `/rosout` records of the node.
//! - `rclpy_parameter_client`: list (prefixes, depth), get, set (valid, out of range,
//!   read-only), describe, set_parameters_atomically and `/parameter_events`, with rclpy's
//!   `AsyncParameterClient` (`tests/interop/ros2/params.py`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;

const NODE: &str = env!("CARGO_BIN_EXE_ringpack-node");
const PUBLISHER: &str = env!("CARGO_BIN_EXE_engine-cycle-publisher");

/// The `env.sh` of the ROS 2 stack, or `None` after a loud skip message (a panic with
/// `RINGPACK_REQUIRE_ROS2=1`).
fn ros2_env(test: &str) -> Option<PathBuf> {
    let require = std::env::var("RINGPACK_REQUIRE_ROS2").is_ok_and(|v| v == "1");
    let env = std::env::var_os("RINGPACK_ROS2_ENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| common::repo_root().join("target/ros2/env.sh"));
    let why = if !env.is_file() {
        Some(format!(
            "no ROS 2 stack at {} (run tests/interop/ros2/setup.sh)",
            env.display()
        ))
    } else {
        match Command::new("unshare").args(["-n", "true"]).output() {
            Ok(o) if o.status.success() => None,
            Ok(o) => Some(format!(
                "`unshare -n` fails here (it needs root): {}",
                String::from_utf8_lossy(&o.stderr).trim()
            )),
            Err(e) => Some(format!("cannot run unshare: {e}")),
        }
    };
    match why {
        None => Some(env),
        Some(why) if require => panic!("{test}: RINGPACK_REQUIRE_ROS2=1 but {why}"),
        Some(why) => {
            eprintln!(
                "\n==================== SKIPPED {test} ====================\n\
                 {why}; the real-ROS 2 tests did not run. Set RINGPACK_REQUIRE_ROS2=1 to make \
                 this a failure.\n"
            );
            None
        }
    }
}

/// Runs `script` with `sh` in a new network namespace with only loopback up.
fn in_netns(script: &str) -> Output {
    Command::new("unshare")
        .args(["-n", "sh", "-c"])
        .arg(format!(
            "ip link set lo up || exit 97\nexport ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST\n{script}"
        ))
        .output()
        .expect("run unshare")
}

fn sh_quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}

/// The node's command line: the default configuration at 6 cells per flank, recording into
/// `bag`, plus `extra`.
fn node_cmd(bag: &Path, extra: &str) -> String {
    format!(
        "{} --ros-args --params-file {} -p solver.cells_per_flank:=6 -p node.record_path:={} {extra}",
        sh_quote(Path::new(NODE)),
        sh_quote(&common::config_path()),
        sh_quote(bag)
    )
}

/// Every message of the bag in `dir`, by topic, as hex of the recorded bytes, in log order.
fn bag_messages(dir: &Path) -> BTreeMap<String, Vec<String>> {
    let mcap = std::fs::read_dir(dir)
        .expect("bag dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .expect("an .mcap file in the bag");
    let bytes = std::fs::read(&mcap).expect("read mcap");
    let mut out: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).expect("mcap stream") {
        let m = m.expect("mcap message");
        let hex: String = m.data.iter().map(|b| format!("{b:02x}")).collect();
        out.entry(m.channel.topic.clone()).or_default().push(hex);
    }
    out
}

fn show(o: &Output) -> String {
    format!(
        "exit {:?}\n--- stdout\n{}\n--- stderr\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Starts the node in the background, runs `client`, stops the node with SIGINT and waits
/// for it; exits with the client's status.
fn with_node(node: &str, client: &str, node_log: &Path) -> String {
    format!(
        "{node} > {log} 2>&1 &\nnode=$!\n{client}\nrc=$?\nkill -INT $node\nwait $node\n\
         echo \"node exit $?\" >> {log}\nexit $rc",
        log = sh_quote(node_log)
    )
}

#[test]
fn rclpy_drives_the_node_bit_identically() {
    let Some(env) = ros2_env("rclpy_drives_the_node_bit_identically") else {
        return;
    };
    let dir = common::fresh_dir("ros2_rclpy_drive");
    std::fs::create_dir_all(&dir).unwrap();
    // 1. The reference: engine-cycle-publisher in lockstep, 5-degree samples over one cycle.
    let bag_a = dir.join("by_publisher");
    let publisher = format!(
        "{} --config {} --resolution-deg 5 --cycles 1 --pace lockstep",
        sh_quote(Path::new(PUBLISHER)),
        sh_quote(&common::config_path())
    );
    let o = in_netns(&with_node(
        &node_cmd(&bag_a, ""),
        &publisher,
        &dir.join("node_a.log"),
    ));
    let log_a = std::fs::read_to_string(dir.join("node_a.log")).unwrap_or_default();
    assert!(o.status.success(), "reference run: {}\n{log_a}", show(&o));
    let a = bag_messages(&bag_a);
    let input = |t: &str| a.get(t).cloned().unwrap_or_default();
    let pressure = input("/engine/cylinder_pressure");
    assert_eq!(pressure.len(), 145, "reference inputs");
    let mut outputs = serde_json::Map::new();
    for (t, v) in &a {
        if let Some(rel) = t.strip_prefix('/').filter(|r| r.starts_with("ringpack/")) {
            outputs.insert(rel.to_string(), serde_json::json!(v));
        }
    }
    assert_eq!(
        a.get("/ringpack/piston_forces").map(Vec::len),
        Some(145),
        "reference outputs"
    );
    let reference = serde_json::json!({
        "pressure": pressure,
        "kinematics": input("/engine/piston_kinematics"),
        "outputs": outputs,
        "node_logger": "ringpack",
    });
    let ref_path = dir.join("reference.json");
    std::fs::write(&ref_path, reference.to_string()).unwrap();

    // 2. rclpy drives a fresh node with the same inputs.
    let drive = format!(
        ". {}\npython {} {} > {} 2> {}",
        sh_quote(&env),
        sh_quote(&common::repo_root().join("tests/interop/ros2/drive.py")),
        sh_quote(&ref_path),
        sh_quote(&dir.join("drive.json")),
        sh_quote(&dir.join("drive.err")),
    );
    let o = in_netns(&with_node(
        &node_cmd(&dir.join("by_rclpy"), ""),
        &drive,
        &dir.join("node_b.log"),
    ));
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap_or_default();
    let report = read("drive.json");
    assert!(
        o.status.success(),
        "rclpy run: {}\ndrive.py stdout: {report}\ndrive.py stderr: {}\nnode: {}",
        show(&o),
        read("drive.err"),
        read("node_b.log")
    );
    let r: serde_json::Value = serde_json::from_str(report.trim()).expect("drive.py report");
    eprintln!("drive.py: {r}");
    assert_eq!(r["samples"], 145);
    assert_eq!(r["ringpack/piston_forces"], 145);
    assert!(r["diagnostics"].as_u64() >= Some(1), "{r}");
    assert!(
        r["diagnostics_stamped"] == r["diagnostics"],
        "unstamped diagnostics: {r}"
    );
    assert!(
        r["rosout_from_node"].as_u64() >= Some(1),
        "no /rosout record of the node: {r}"
    );
}

#[test]
fn rclpy_parameter_client() {
    let Some(env) = ros2_env("rclpy_parameter_client") else {
        return;
    };
    let dir = common::fresh_dir("ros2_rclpy_params");
    std::fs::create_dir_all(&dir).unwrap();
    let client = format!(
        ". {}\npython {} > {} 2> {}",
        sh_quote(&env),
        sh_quote(&common::repo_root().join("tests/interop/ros2/params.py")),
        sh_quote(&dir.join("params.json")),
        sh_quote(&dir.join("params.err")),
    );
    let o = in_netns(&with_node(
        &node_cmd(&dir.join("bag"), ""),
        &client,
        &dir.join("node.log"),
    ));
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap_or_default();
    assert!(
        o.status.success(),
        "{}\nparams.py stdout: {}\nparams.py stderr: {}\nnode: {}",
        show(&o),
        read("params.json"),
        read("params.err"),
        read("node.log")
    );
    let r: serde_json::Value = serde_json::from_str(read("params.json").trim()).expect("report");
    eprintln!("params.py: {r}");
    assert_eq!(
        r["list_reservoirs_depth1"].as_array().map(Vec::len),
        Some(4)
    );
    assert!(r["out_of_range_reason"]
        .as_str()
        .is_some_and(|s| s.contains("1e-3")));
    assert!(r["read_only_reason"]
        .as_str()
        .is_some_and(|s| s.contains("read-only")));
}

/// `launch-scripts/crank_piston.sh`: two crank trains of 5 kg m^2 at 1800 rpm, each with its
/// own ringpack-node (namespaces `/a` and `/b`), two lockstep cycles at 5-degree steps; `/a`
/// puts the node's ring friction into its torque balance, `/b` does not. The friction work
/// of `/a` (the held friction torque over each step's crank angle) must be what its kinetic
/// energy lost to friction (the discrete energy balance closes), agree with the node's own
/// friction power integrated over time, and predict the speed difference of the two runs:
/// J (omega_b^2 - omega_a^2) / 2 = -W_f - T_load (theta_b - theta_a), up to the gas work
/// over the small angle difference (1 % of W_f here).
#[test]
fn crank_piston_friction_feedback() {
    let Some(env) = ros2_env("crank_piston_friction_feedback") else {
        return;
    };
    let dir = common::fresh_dir("ros2_crank_piston");
    let table = dir.join("table");
    let o = Command::new(common::RINGPACK)
        .args(["simulate", "--cycles", "1", "--cells", "6", "--config"])
        .arg(common::config_path())
        .args(["-p", "output.output_interval_deg=1.0", "--out"])
        .arg(&table)
        .output()
        .expect("ringpack simulate");
    assert!(o.status.success(), "pressure table: {}", show(&o));
    let script = common::repo_root().join("launch-scripts/crank_piston.sh");
    let run = |ns: &str, extra: &str| {
        format!(
            "RINGPACK_CRANK_NETNS=inside RINGPACK_ROS2_ENV={env} PRESSURE_CSV={csv} OUT={out} \
             RINGPACK_NS=/{ns} {script} 2 {extra} > {log} 2>&1",
            env = sh_quote(&env),
            csv = sh_quote(&table.join("timeseries.csv")),
            out = sh_quote(&dir.join(ns)),
            script = sh_quote(&script),
            log = sh_quote(&dir.join(format!("{ns}.log"))),
        )
    };
    let o = in_netns(&format!(
        "{} &\na=$!\n{}\nb=$?\nwait $a\na=$?\necho \"a $a b $b\"\n[ $a = 0 ] && [ $b = 0 ]",
        run("a", ""),
        run("b", "-- --no-feedback")
    ));
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap_or_default();
    assert!(
        o.status.success(),
        "{}\na: {}\nb: {}",
        show(&o),
        read("a.log"),
        read("b.log")
    );
    let summary = |ns: &str| -> serde_json::Value {
        serde_json::from_str(read(&format!("{ns}/summary.json")).trim()).expect("summary")
    };
    let (a, b) = (summary("a"), summary("b"));
    eprintln!("with friction feedback: {a}\nwithout: {b}");
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    assert_eq!(a["steps"], 288);
    assert_eq!(a["feedback"], true);
    assert_eq!(b["feedback"], false);
    let wf = f(&a, "friction_work_j");
    assert!(wf < 0.0, "friction must take energy out: {wf}");
    // The discrete energy balance of the feedback run closes to round-off.
    let balance = f(&a, "gas_work_j") + f(&a, "load_work_j") + wf;
    let dke = f(&a, "kinetic_energy_change_j");
    assert!(
        (dke - balance).abs() <= 1e-9 * f(&a, "gas_work_j").abs(),
        "kinetic energy change {dke} J, works {balance} J"
    );
    // The friction work from the torque balance is the node's friction power over time.
    let node_e = f(&a, "node_friction_energy_j");
    assert!(
        ((node_e - wf) / wf).abs() < 0.01,
        "friction work {wf} J from the torque, {node_e} J from ring_friction_power"
    );
    // The feedback slows the crank by what the friction work predicts.
    let j = f(&a, "inertia_kg_m2");
    let ke_diff = 0.5 * j * (f(&b, "omega_end").powi(2) - f(&a, "omega_end").powi(2));
    let predicted = -wf - f(&a, "load_torque_nm") * (f(&b, "theta_end") - f(&a, "theta_end"));
    assert!(
        f(&b, "omega_end") > f(&a, "omega_end"),
        "friction did not slow the crank"
    );
    assert!(
        (ke_diff - predicted).abs() < 0.01 * wf.abs(),
        "J (wb^2 - wa^2) / 2 = {ke_diff} J, predicted from the friction work {predicted} J \
         (W_f = {wf} J)"
    );
}
