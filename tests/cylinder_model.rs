//! The shipped example engines' cylinder pressure from the 0-D cylinder model
//! (`cylinder_pressure.source: model`): the numbers an engine engineer checks first.
//! `cargo test --release --test cylinder_model -- --nocapture` prints the table.

use std::path::Path;

use ringpack::io::config::Config;
use ringpack::io::trace::load_engine_cycle;
use ringpack::physics::engine::{PressureCycleStats, PressureSource};

fn stats(name: &str) -> (PressureCycleStats, f64) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("config");
    let cfg = Config::load(&dir.join(name)).unwrap_or_else(|e| panic!("{e}"));
    let cycle = load_engine_cycle(&cfg.engine_cycle, &cfg.base_dir).expect("engine cycle");
    let PressureSource::Model(model) = cycle.pressure_source() else {
        panic!("{name}: cylinder_pressure.source is not model");
    };
    let s = cycle
        .pressure_source()
        .cycle_stats(&cfg.engine_cycle.engine.slider_crank());
    eprintln!(
        "{name}: peak {:.2} bar at {:.2} deg, IMEP net {:.2} bar, gross {:.2} bar, {:.2} bar \
         at EVO ({} deg), blowdown {:.3} bar/deg, trapped {:.3} bar {:.1} K, {} cycles",
        s.peak_pressure_pa / 1e5,
        s.peak_crank_angle_deg,
        s.imep_net_pa / 1e5,
        s.imep_gross_pa / 1e5,
        s.pressure_at_exhaust_valve_opening_pa.unwrap_or(f64::NAN) / 1e5,
        s.exhaust_valve_opening_deg.unwrap_or(f64::NAN),
        s.max_blowdown_rate_pa_per_deg.unwrap_or(f64::NAN) / 1e5,
        model.report().trapped_pressure_pa / 1e5,
        model.report().trapped_temperature_k,
        model.report().cycles_to_periodic,
    );
    (
        s,
        model.report().energy_residual_j() / model.report().heat_released_j.max(1.0),
    )
}

/// Full-load HD diesel: peak 5-15 deg after firing TDC, 8-12 bar at exhaust-valve opening
/// (about 130 deg after TDC), peak pressure of the 150-200 bar class.
#[test]
fn hd_diesel_cylinder_pressure_is_a_full_load_hd_diesels() {
    let (s, energy) = stats("hd_diesel_baseline.yaml");
    let after_tdc = s.peak_crank_angle_deg - 360.0;
    assert!(
        (5.0..=15.0).contains(&after_tdc),
        "peak {after_tdc} deg ATDC"
    );
    let p_evo = s.pressure_at_exhaust_valve_opening_pa.unwrap();
    assert!((8e5..=12e5).contains(&p_evo), "{p_evo} Pa at EVO");
    assert!(
        (140e5..=200e5).contains(&s.peak_pressure_pa),
        "{}",
        s.peak_pressure_pa
    );
    assert!(energy.abs() < 1e-8, "energy residual {energy}");
}

/// Thesis 4.2, Fig. 4-22: "the peak pressure is approximately around 3.2 bars" motored at
/// 150 mbar intake; the model's inputs are typical values, none fitted to it.
#[test]
fn si_150_mbar_motored_peak_is_the_thesis() {
    let (s, _) = stats("si_150mbar_motored.yaml");
    assert!(
        (s.peak_pressure_pa / 3.2e5 - 1.0).abs() < 0.05,
        "{} Pa",
        s.peak_pressure_pa
    );
    assert!((s.peak_crank_angle_deg - 360.0).abs() < 1.0);
    // Motored: pumping and wall heat make the net IMEP negative.
    assert!(s.imep_net_pa < 0.0);
    let (s110, _) = stats("si_110mbar_motored.yaml");
    assert!(s110.peak_pressure_pa < s.peak_pressure_pa);
}

/// Thesis 4.1, Fig. 4-1: "the peak pressure is around 19 bars" firing at 500 mbar. With a
/// stoichiometric charge burnt at MBT phasing the model peaks higher (docs/cylinder.md
/// gives the number and what it would take); this checks the firing cycle's shape.
#[test]
fn si_500_mbar_firing_peaks_after_tdc() {
    let (s, energy) = stats("si_500mbar_firing.yaml");
    let after_tdc = s.peak_crank_angle_deg - 360.0;
    assert!(
        (5.0..=25.0).contains(&after_tdc),
        "peak {after_tdc} deg ATDC"
    );
    assert!(s.peak_pressure_pa > 15e5 && s.peak_pressure_pa < 35e5);
    assert!(s.imep_net_pa > 2e5, "{}", s.imep_net_pa);
    assert!(energy.abs() < 1e-8, "energy residual {energy}");
}
