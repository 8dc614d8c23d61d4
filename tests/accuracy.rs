//! Solver accuracy against a reference run (issue 5): one cycle of the HD diesel baseline
//! at a small cell count, every setting compared with the reference of
//! `ringpack::run::accuracy::reference_solver` (ESDIRK4, local error 1e-8, steps <= 0.05
//! deg) on ring lift, twist, region pressures, blowby and reservoir oil.
//!
//! What is shown here: BDF2 with error control is far closer to the reference than
//! backward Euler at the input interval (the scheme before issue 5), a tighter tolerance
//! brings every measure closer, TR-BDF2 is closer than BDF2 at the same tolerance and
//! ESDIRK4 closer than TR-BDF2 on lift, twist and oil, and the default (ESDIRK4 at a
//! local error of 3e-6, 3e-5 for the flank cell pressures) meets the full criteria (lift
//! 0.5 µm, twist 1 % of its range, pressures 1 % of their peak, blowby and oil 1 %). The
//! hardest event is the oil control ring's bounce after firing TDC; see BENCHMARKS.md
//! "Accuracy".

use std::path::Path;

use ringpack::io::config::Config;
use ringpack::io::trace::load_engine_cycle;
use ringpack::numerics::params::{SolverParams, TimeScheme};
use ringpack::physics::engine::EngineCycle;
use ringpack::run::accuracy::{record_cycles, reference_solver, Accuracy, CycleRecord, Limits};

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
    record_cycles(&cfg.ring_pack, solver, cycle, interval, 1.0, 1)
        .unwrap_or_else(|e| panic!("{solver:?}: {e}"))
        .remove(0)
}

#[test]
fn error_control_converges_towards_the_reference() {
    let (cfg, cycle) = baseline();
    let interval = cfg.output.input_interval_deg;
    let reference = run(&cfg, &cycle, &reference_solver(&cfg.solver), interval);
    // one error test on every unknown, so that the schemes and tolerances are compared
    // on equal terms
    let with = |time_scheme: TimeScheme, tol: f64| SolverParams {
        time_scheme,
        local_error_tolerance: tol,
        flank_pressure_error_factor: 1.0,
        ..cfg.solver.clone()
    };
    let cases = [
        (
            "backward Euler at the input interval",
            with(TimeScheme::BackwardEuler, 0.0),
        ),
        (
            "BDF2, tolerance 1e-3 (the default before TR-BDF2)",
            with(TimeScheme::Bdf2, 1e-3),
        ),
        ("BDF2, tolerance 1e-4", with(TimeScheme::Bdf2, 1e-4)),
        ("TR-BDF2, tolerance 1e-4", with(TimeScheme::TrBdf2, 1e-4)),
        ("ESDIRK4, tolerance 1e-4", with(TimeScheme::Esdirk4, 1e-4)),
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
    let (be, bdf2, bdf2_tight, tr_bdf2, esdirk4) = (acc[0], acc[1], acc[2], acc[3], acc[4]);
    // BDF2 with error control beats backward Euler on every measure
    for (what, d, b) in [
        ("lift", bdf2.lift_m, be.lift_m),
        ("pressure", bdf2.pressure_of_peak, be.pressure_of_peak),
        ("blowby", bdf2.blowby, be.blowby),
        ("oil", bdf2.oil, be.oil),
    ] {
        assert!(
            d < 0.5 * b,
            "{what}: BDF2 1e-3 {d:.3e} vs backward Euler {b:.3e}"
        );
    }
    // a tighter tolerance is closer to the reference
    closer(
        ("BDF2 1e-4", &bdf2_tight),
        ("BDF2 1e-3", &bdf2),
        &["lift", "pressure", "oil"],
    );
    // at the same tolerance TR-BDF2 is closer than BDF2, twist included (it damps the
    // rings' twist oscillations far less)
    closer(
        ("TR-BDF2 1e-4", &tr_bdf2),
        ("BDF2 1e-4", &bdf2_tight),
        &["lift", "twist", "pressure", "oil"],
    );
    // and the fourth-order ESDIRK4 closer than TR-BDF2 on the ring motion and the oil,
    // with a third of its steps (the step follows its embedded third-order estimate, the
    // result is fourth order); the pressures are as close (0.06 against 0.05 % of their
    // peak at 8 cells)
    closer(
        ("ESDIRK4 1e-4", &esdirk4),
        ("TR-BDF2 1e-4", &tr_bdf2),
        &["lift", "twist", "oil"],
    );
    assert!(
        esdirk4.pressure_of_peak < 2.0 * tr_bdf2.pressure_of_peak,
        "{esdirk4:?} against {tr_bdf2:?}"
    );
    assert!(bdf2.blowby <= Limits::ISSUE_5.blowby, "{bdf2:?}");
}

/// Asserts that `better` is closer to the reference than `worse` on each named measure
/// (`lift`, `twist`, `pressure`, `oil`).
fn closer(better: (&str, &Accuracy), worse: (&str, &Accuracy), measures: &[&str]) {
    let pick = |a: &Accuracy, what: &str| match what {
        "lift" => a.lift_m,
        "twist" => a.twist_of_range,
        "pressure" => a.pressure_of_peak,
        "oil" => a.oil,
        _ => panic!("no measure {what}"),
    };
    for &what in measures {
        let (b, w) = (pick(better.1, what), pick(worse.1, what));
        assert!(b < w, "{what}: {} {b:.3e} vs {} {w:.3e}", better.0, worse.0);
    }
}

/// The full criteria of issue 5 for the default settings (ESDIRK4, local error 3e-6), on
/// the first cycle at 8 cells. At 10 and 40 cells the same settings meet them on the
/// first cycle too; later cycles drift apart from the reference at the oil control ring's
/// bounce after firing TDC, for any tolerance (`ringpack bench --cells 40 --warmup 1
/// --accuracy`; BENCHMARKS.md, "Accuracy").
#[test]
fn default_settings_meet_the_issue_5_criteria() {
    let (cfg, cycle) = baseline();
    let interval = cfg.output.input_interval_deg;
    let reference = run(&cfg, &cycle, &reference_solver(&cfg.solver), interval);
    let r = run(&cfg, &cycle, &cfg.solver, interval);
    let a = Accuracy::compare(&reference, &r).expect("same samples");
    println!(
        "default ({} steps, reference {}):\n{}",
        r.steps,
        reference.steps,
        a.render(&Limits::ISSUE_5)
    );
    assert!(
        a.within(&Limits::ISSUE_5),
        "\n{}",
        a.render(&Limits::ISSUE_5)
    );
}

/// Recording every cycle of a run gives, for its first cycle, what a run of one cycle
/// records, and the records of two cycles meet at the boundary sample.
#[test]
fn every_cycle_of_a_run_is_recorded_on_its_own() {
    let (cfg, cycle) = baseline();
    let interval = cfg.output.input_interval_deg;
    let all = record_cycles(&cfg.ring_pack, &cfg.solver, &cycle, interval, 1.0, 2)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(all.len(), 2);
    assert_eq!(all[0], run(&cfg, &cycle, &cfg.solver, interval));
    for r in &all {
        assert_eq!(r.angle_deg.len(), 721);
        assert_eq!((r.angle_deg[0], r.angle_deg[720]), (0.0, 720.0));
        assert!(
            r.steps > 0 && r.blowby_kg > 0.0,
            "{:?}",
            (r.steps, r.blowby_kg)
        );
    }
    assert_eq!(all[0].lift_m[0][720], all[1].lift_m[0][0]);
    assert_eq!(
        all[0].region_pressure_pa[0][720],
        all[1].region_pressure_pa[0][0]
    );
    // the second cycle's totals are its own, not the run's
    assert!(all[1].blowby_kg < 1.5 * all[0].blowby_kg, "{all:?}");
}
