//! `ringpack-node-bench` runs 20 samples over loopback DDS and prints its report. No timing
//! is checked: only that the run completes, loses nothing and reports every figure.

mod common;

use std::process::Command;

#[test]
fn bench_runs_20_samples_and_reports() {
    let domain = common::domain();
    let out = Command::new(env!("CARGO_BIN_EXE_ringpack-node-bench"))
        .args([
            "--samples",
            "20",
            "--window",
            "4",
            "--max-wall-s",
            "120",
            "--domain",
            &domain.to_string(),
            "--ros-args",
            "-p",
            "solver.cells_per_flank:=6",
        ])
        .output();
    let out = match out {
        Ok(o) => o,
        Err(e) => panic!("cannot run ringpack-node-bench: {e}"),
    };
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "status {:?}\nstdout:\n{stdout}\nstderr:\n{stderr}",
        out.status
    );
    for needle in [
        "model per sample: n 19",
        "20 sent, 20 ring_states received, 0 lost",
        "end-to-end latency: n 20",
        "DDS overhead",
        "memory growth",
        "20 processed, 0 rejected",
    ] {
        assert!(
            stdout.contains(needle),
            "`{needle}` missing from:\n{stdout}"
        );
    }
}
