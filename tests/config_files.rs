//! Every example engine in `config/` loads with `Config::load`.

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
