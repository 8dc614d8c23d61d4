//! Solver accuracy against a reference run (issue 5): one cycle of the HD diesel baseline
//! at a small cell count, every setting compared with the reference of
//! `ringpack::run::accuracy::reference_solver` (BDF2, local error 1e-7, steps <= 0.05 deg)
//! on ring lift, twist, region pressures, blowby and reservoir oil.
//!
//! What is shown here: the default (BDF2 with error control) is far closer to the
//! reference than backward Euler at the input interval (the scheme before issue 5), a
//! tighter tolerance brings every measure closer, and blowby is within the 1 % criterion.
//! What is NOT met yet (ignored test below): the full criteria (lift 0.5 µm, twist 1 %,
//! pressures 1 %, oil 1 %); the lift error is set by fast ring transitions (at 10 cells the
//! oil control ring's bounce after firing TDC, at 40 cells a top-ring transition), see
//! BENCHMARKS.md "Accuracy".

use std::path::Path;

use ringpack::io::config::Config;
use ringpack::io::trace::load_engine_cycle;
use ringpack::numerics::params::{SolverParams, TimeScheme};
use ringpack::physics::engine::EngineCycle;
use ringpack::run::accuracy::{record_cycle, reference_solver, Accuracy, CycleRecord, Limits};

/// Control volumes per flank (small, so that the reference stays quick).
const CELLS: usize = 8;

fn baseline() -> (Config, EngineCycle) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/hd_diesel_baseline.yaml");
    let mut cfg = Config::load(&path).unwrap_or_else(|e| panic!("{e}"));
    cfg.solver.cells_per_flank = CELLS;
    let cycle = load_engine_cycle(&cfg.engine_cycle, &cfg.base_dir).expect("engine cycle");
    (cfg, cycle)
}

fn run(cfg: &Config, cycle: &EngineCycle, solver: &SolverParams, interval: f64) -> CycleRecord {
    record_cycle(&cfg.ring_pack, solver, cycle, interval, 1.0, 1)
        .unwrap_or_else(|e| panic!("{solver:?}: {e}"))
}

#[test]
fn error_control_converges_towards_the_reference() {
    let (cfg, cycle) = baseline();
    let interval = cfg.output.input_interval_deg;
    let reference = run(&cfg, &cycle, &reference_solver(&cfg.solver), interval);
    let with_tol = |tol: f64| SolverParams {
        local_error_tolerance: tol,
        ..cfg.solver.clone()
    };
    let euler = SolverParams {
        time_scheme: TimeScheme::BackwardEuler,
        local_error_tolerance: 0.0,
        ..cfg.solver.clone()
    };
    let cases = [
        ("backward Euler at the input interval", euler),
        ("BDF2, the default", cfg.solver.clone()),
        ("BDF2, tolerance 1e-4", with_tol(1e-4)),
    ];
    let mut acc = Vec::new();
    for (name, solver) in &cases {
        let r = run(&cfg, &cycle, solver, interval);
        let a = Accuracy::compare(&reference, &r).expect("same samples");
        println!(
            "{name} ({} steps, reference {}):\n{}",
            r.steps,
            reference.steps,
            a.render(&Limits::ISSUE_5)
        );
        acc.push(a);
    }
    assert!(
        cfg.solver.local_error_tolerance > 1e-4,
        "default looser than 1e-4"
    );
    let (be, default, tight) = (acc[0], acc[1], acc[2]);
    // BDF2 with error control beats backward Euler on every measure
    for (what, d, b) in [
        ("lift", default.lift_m, be.lift_m),
        ("pressure", default.pressure_of_peak, be.pressure_of_peak),
        ("blowby", default.blowby, be.blowby),
        ("oil", default.oil, be.oil),
    ] {
        assert!(
            d < 0.5 * b,
            "{what}: default {d:.3e} vs backward Euler {b:.3e}"
        );
    }
    // a tighter tolerance is closer to the reference
    for (what, t, d) in [
        ("lift", tight.lift_m, default.lift_m),
        ("pressure", tight.pressure_of_peak, default.pressure_of_peak),
        ("oil", tight.oil, default.oil),
    ] {
        assert!(t < d, "{what}: tolerance 1e-4 {t:.3e} vs default {d:.3e}");
    }
    assert!(default.blowby <= Limits::ISSUE_5.blowby, "{default:?}");
}

/// The full criteria of issue 5 for the default settings: not met yet (the oil control
/// ring's bounce after firing TDC needs a finer step than the default tolerance gives).
/// Run with `cargo test --release --test accuracy -- --ignored`.
#[test]
#[ignore = "not met yet: lift, twist, pressure and oil errors of the default exceed the issue-5 limits (BENCHMARKS.md, Accuracy)"]
fn default_settings_meet_the_issue_5_criteria() {
    let (cfg, cycle) = baseline();
    let interval = cfg.output.input_interval_deg;
    let reference = run(&cfg, &cycle, &reference_solver(&cfg.solver), interval);
    let r = run(&cfg, &cycle, &cfg.solver, interval);
    let a = Accuracy::compare(&reference, &r).expect("same samples");
    assert!(
        a.within(&Limits::ISSUE_5),
        "\n{}",
        a.render(&Limits::ISSUE_5)
    );
}
