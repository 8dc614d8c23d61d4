//! Every example engine in `config/` loads with `Config::load` and starts.

use std::path::Path;

use ringpack::io::config::Config;

#[test]
fn every_file_in_config_loads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("config");
    let mut loaded = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("config/ is readable") {
        let path = entry.expect("directory entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("yaml") {
            continue;
        }
        match Config::load(&path) {
            Ok(config) => {
                assert_eq!(config.base_dir, dir);
                loaded.push(path.file_name().map(|n| n.to_string_lossy().into_owned()));
            }
            Err(e) => panic!("{e}"),
        }
    }
    loaded.sort();
    let expected = [
        "hd_diesel_baseline.yaml",
        "si_110mbar_motored.yaml",
        "si_150mbar_motored.yaml",
        "si_500mbar_firing.yaml",
    ];
    for name in expected {
        assert!(
            loaded.iter().any(|n| n.as_deref() == Some(name)),
            "{name} missing from config/ ({loaded:?})"
        );
    }
}

#[test]
fn example_engines_match_the_thesis() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("config");
    let load = |name: &str| Config::load(&dir.join(name)).unwrap_or_else(|e| panic!("{e}"));
    let hd = load("hd_diesel_baseline.yaml");
    // Table 3-1: 10 um for rings 1 and 2, 5 um for the oil ring.
    for (ring, h) in hd.ring_pack.rings.iter().zip([10e-6, 10e-6, 5e-6]) {
        let r = ring.reservoirs;
        assert_eq!([r.tod_m, r.tid_m, r.bid_m, r.bod_m], [h; 4]);
    }
    let si = load("si_500mbar_firing.yaml");
    assert_eq!(si.ring_pack.bore_m, 0.0866); // Table 4-1
    let r = si.ring_pack.rings[0].reservoirs; // Table 4-3
    assert_eq!(
        [r.tod_m, r.tid_m, r.bid_m, r.bod_m],
        [10e-6, 10e-6, 10e-6, 40e-6]
    );
    let si110 = load("si_110mbar_motored.yaml");
    let r = si110.ring_pack.rings[0].reservoirs; // Table 4-8
    assert_eq!(
        [r.tod_m, r.tid_m, r.bid_m, r.bod_m],
        [5e-6, 5e-6, 5e-6, 40e-6]
    );
    assert_eq!(
        si110.engine_cycle.cylinder_pressure.synthetic.mode,
        ringpack::physics::engine::PressureMode::Motored
    );
}

/// Every example engine starts at its own resolution (40 cells): the first 30 deg of the
/// first cycle advance without a solver failure. Regression: with error-controlled BDF2
/// and `min_step_deg` 1e-5, `si_500mbar_firing.yaml` stopped at 2 deg ("no convergence at
/// the minimum step"), at 10 % and at 90 % initial groove fill (the draining study's
/// start): a cell of the top ring's lower flank, full of oil, cavitating while the ring
/// lifts, where Newton only converges at steps below 1e-5 deg.
#[test]
fn every_example_engine_runs_its_first_30_degrees() {
    use ringpack::io::trace::load_engine_cycle;
    use ringpack::run::offline::run_samples;
    use ringpack::run::simulation::Simulation;

    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("config");
    let cases = [
        ("hd_diesel_baseline.yaml", None),
        ("si_110mbar_motored.yaml", None),
        ("si_150mbar_motored.yaml", None),
        ("si_500mbar_firing.yaml", None),
        ("si_500mbar_firing.yaml", Some(0.9)),
    ];
    for (name, fill) in cases {
        let mut cfg = Config::load(&dir.join(name)).unwrap_or_else(|e| panic!("{e}"));
        if let Some(f) = fill {
            cfg.ring_pack.rings[0].initial_groove_oil_fill = f;
        }
        let cycle = load_engine_cycle(&cfg.engine_cycle, &cfg.base_dir).expect("engine cycle");
        let interval = cfg.output.input_interval_deg;
        let samples = (30.0 / interval).round() as u64 + 1;
        let mut sim = Simulation::new(cfg.ring_pack.clone(), &cfg.solver);
        if let Err(e) = run_samples(&mut sim, &cycle, interval, 0..samples, |_, _, _, _| {}) {
            panic!("{name} (top groove fill {fill:?}): {e}");
        }
    }
}
