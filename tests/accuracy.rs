//! Solver accuracy judged on the per-cycle outputs an engineer reads
//! (`ringpack::run::figures`): blowby, reverse flow, every reservoir's accumulated oil,
//! the groove and flank inventory changes, lift extrema, lift-off and landing angles,
//! land and groove pressure peaks and their angles, friction power. One cycle of the HD
//! diesel baseline at a small cell count (CI-sized).
//!
//! What is shown here: the default time settings (ESDIRK4, local error 3e-6, 3e-5 for
//! the flank cell pressures) are within every limit of the time reference
//! (`reference_solver`, the same cells); backward Euler at the input interval (the scheme
//! before error control) is not, and farther on every kind of figure; the reference is
//! converged in time (a tenth of its tolerance moves no figure by a tenth of its limit);
//! a cycle's figures are its own and close the oil balances of the flanks and grooves.

use std::path::Path;

use ringpack::io::config::Config;
use ringpack::io::trace::load_engine_cycle;
use ringpack::numerics::params::{SolverParams, TimeScheme};
use ringpack::physics::engine::EngineCycle;
use ringpack::run::accuracy::{check, record_cycles, reference_solver, Reference};
use ringpack::run::figures::{compare, Comparison, CycleFigures, Group, Limits};

/// Control volumes per flank (small, so that the reference stays quick).
const CELLS: usize = 8;

fn baseline() -> (Config, EngineCycle) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/hd_diesel_baseline.yaml");
    let mut cfg = Config::load(&path).unwrap_or_else(|e| panic!("{e}"));
    cfg.solver.cells_per_flank = CELLS;
    let cycle = load_engine_cycle(&cfg.engine_cycle, &cfg.base_dir).expect("engine cycle");
    (cfg, cycle)
}

fn run(cfg: &Config, cycle: &EngineCycle, solver: &SolverParams) -> CycleFigures {
    record_cycles(
        &cfg.ring_pack,
        solver,
        cycle,
        cfg.output.input_interval_deg,
        1,
    )
    .unwrap_or_else(|e| panic!("{solver:?}: {e}"))
    .remove(0)
}

/// The largest error of `group` in `c`, in the group's measure.
fn worst(c: &Comparison, group: Group) -> f64 {
    c.worst_where(|d| d.group == group).map_or(0.0, |d| d.error)
}

#[test]
fn default_time_settings_meet_the_criteria_and_backward_euler_does_not() {
    let (cfg, cycle) = baseline();
    let reference = run(&cfg, &cycle, &reference_solver(&cfg.solver));
    let default = run(&cfg, &cycle, &cfg.solver);
    let backward_euler = run(
        &cfg,
        &cycle,
        &SolverParams {
            time_scheme: TimeScheme::BackwardEuler,
            local_error_tolerance: 0.0,
            ..cfg.solver.clone()
        },
    );
    let d = compare(&reference, &default, &Limits::ENGINEERING).expect("same pack");
    let be = compare(&reference, &backward_euler, &Limits::ENGINEERING).expect("same pack");
    println!(
        "default ({} steps, reference {}):\n{}",
        default.steps,
        reference.steps,
        d.render(None)
    );
    println!("backward Euler:\n{}", be.render(None));
    assert!(d.within(), "\n{}", d.render(None));
    assert!(!be.within(), "\n{}", be.render(None));
    for g in [Group::Gas, Group::Oil, Group::Lift, Group::Pressure] {
        assert!(
            worst(&d, g) < worst(&be, g),
            "{g:?}: default {} vs backward Euler {}",
            worst(&d, g),
            worst(&be, g)
        );
    }
}

#[test]
fn the_time_reference_is_converged_and_the_report_shows_its_own_error() {
    let (cfg, cycle) = baseline();
    // one cycle at 4 cells: the reference at 8, refined to 16 cells and to a local error
    // of 1e-9
    let mut solver = cfg.solver.clone();
    solver.cells_per_flank = CELLS / 2;
    let reference = Reference {
        solver: reference_solver(&solver),
        cells_factor: 2,
        convergence: true,
    };
    let report = check(
        &cfg.ring_pack,
        &solver,
        &cycle,
        cfg.output.input_interval_deg,
        1,
        &reference,
    )
    .unwrap_or_else(|(what, e)| panic!("{what}: {e}"));
    assert_eq!(report.reference_solver.cells_per_flank, CELLS);
    let own = report.reference_errors().expect("refinements run");
    let [time, space, larger] = &own[0];
    let text = report.render();
    println!("{text}");
    // a tenth of the reference's tolerance moves no figure by a tenth of its limit
    for d in &time.differences {
        assert!(d.ratio() < 0.1, "{d:?}\n{text}");
    }
    // the reference's own error is the larger of the two refinements, figure by figure
    for ((l, t), s) in larger
        .differences
        .iter()
        .zip(&time.differences)
        .zip(&space.differences)
    {
        assert_eq!(l.ratio(), t.ratio().max(s.ratio()), "{}", l.figure);
    }
    for what in [
        "reference's own error",
        "top TOD oil",
        "second landing angle",
        "land_2 peak angle",
        "oil_control friction power",
        "ref. 1 space",
    ] {
        assert!(text.contains(what), "no `{what}` in\n{text}");
    }
}

/// Recording every cycle of a run gives, for its first cycle, what a run of one cycle
/// records; each cycle's flows are its own and close the flank and groove oil balances.
#[test]
fn every_cycle_of_a_run_is_recorded_on_its_own() {
    let (cfg, cycle) = baseline();
    let interval = cfg.output.input_interval_deg;
    let all = record_cycles(&cfg.ring_pack, &cfg.solver, &cycle, interval, 2)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(all.len(), 2);
    assert_eq!(all[0], run(&cfg, &cycle, &cfg.solver));
    for c in &all {
        assert!(c.steps > 0 && c.blowby_kg > 0.0, "{c:?}");
        for r in &c.rings {
            let largest = r.largest_reservoir_oil_kg();
            let into_flanks: f64 = r.reservoir_oil_kg.iter().sum();
            // the flanks gain what the four reservoirs give them
            assert!(
                (r.flank_oil_change_kg - into_flanks).abs() <= 1e-9 * largest,
                "{}: flank {} vs flows {into_flanks}",
                r.name,
                r.flank_oil_change_kg
            );
            assert!(r.friction_power_w > 0.0 && r.lift_max_m > r.lift_min_m);
        }
    }
    // the second cycle's totals are its own, not the run's
    assert!(all[1].blowby_kg < 1.5 * all[0].blowby_kg, "{all:?}");
    for (a, b) in all[0].rings.iter().zip(&all[1].rings) {
        let end = a.groove_oil_kg + b.groove_oil_change_kg;
        assert!((end - b.groove_oil_kg).abs() <= 1e-12 * b.groove_oil_kg.abs().max(1e-9));
    }
}
