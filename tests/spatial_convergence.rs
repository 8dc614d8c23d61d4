//! Spatial convergence of the per-cycle outputs: one cycle of the HD diesel baseline at 6,
//! 12 and 24 cells per flank on the graded grid (cells graded towards the flank ends, cut
//! ends as faces: `physics::geometry::flank_faces`, `solver.flank_grid_clustering` 0.75), and the observed order of the
//! successive differences of the oil at every reservoir and of the blowby.
//!
//! A ring's oil error is measured against its largest reservoir flow (a flow near zero
//! has no meaningful relative error), as the accuracy criteria do. With `E_n` the largest
//! such difference between `n` and `2n` cells over the rings and reservoirs, the observed
//! order is `log2(E_6 / E_12)`; the test fails if it drops below 1 (first order) or if
//! the differences at 12 -> 24 cells grow beyond a fifth of the rings' flows, or the
//! blowby's beyond 2 %. Measured (`cargo test --release --test spatial_convergence --
//! --nocapture`): 0.538 and 0.104 of the ring's largest flow, order 2.37, blowby 9.9e-2
//! and 5.2e-4; with equal cells (`solver.flank_grid_clustering` 0) 0.413 and 0.305, order
//! 0.44, blowby 1.4e-2 and 8.9e-2, which fails. More in `docs/model.md`, "Spatial
//! convergence".

use std::path::Path;

use ringpack::io::config::{parse_override, Config};

/// The case of the measurements in docs/model.md: the synthetic cylinder pressure,
/// cavities at 0 Pa, an untwisted second ring, fixed inner reservoirs.
const PINNED_CASE: [&str; 6] = [
    "cylinder_pressure.source=synthetic",
    "oil.cavitation.model=vacuum",
    "rings.second.static_twist_rad=0.0",
    "rings.top.inner_reservoirs_follow_groove_oil=false",
    "rings.second.inner_reservoirs_follow_groove_oil=false",
    "rings.oil_control.inner_reservoirs_follow_groove_oil=false",
];
use ringpack::io::trace::load_engine_cycle;
use ringpack::physics::geometry::GRADED_FLANK_GRID_CLUSTERING;
use ringpack::run::accuracy::record_cycles;
use ringpack::run::figures::CycleFigures;

fn run(cells: usize) -> CycleFigures {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/hd_diesel_baseline.yaml");
    // the discretisation is judged on one fixed case: the HD baseline with the inputs its
    // measurements were made with (docs/model.md, "Spatial convergence")
    let overrides: Vec<_> = PINNED_CASE
        .iter()
        .map(|o| parse_override(o).unwrap_or_else(|e| panic!("{e}")))
        .collect();
    let mut cfg = Config::load_layered(std::slice::from_ref(&path), &overrides, "ringpack")
        .unwrap_or_else(|e| panic!("{e}"));
    cfg.solver.cells_per_flank = cells;
    cfg.solver.flank_grid_clustering = GRADED_FLANK_GRID_CLUSTERING;
    let cycle = load_engine_cycle(&cfg.engine_cycle, &cfg.base_dir).expect("engine cycle");
    record_cycles(&cfg.ring_pack, &cfg.solver, &cycle, 0.25, 1)
        .unwrap_or_else(|e| panic!("{cells} cells: {e}"))
        .remove(0)
}

/// Largest oil difference between two runs over the rings and reservoirs, each relative to
/// its ring's largest reservoir flow in `fine`; and the blowby's relative difference.
fn differences(coarse: &CycleFigures, fine: &CycleFigures) -> (f64, f64) {
    let mut oil = 0.0f64;
    for (c, f) in coarse.rings.iter().zip(&fine.rings) {
        let largest = f.largest_reservoir_oil_kg();
        for (a, b) in c.reservoir_oil_kg.iter().zip(&f.reservoir_oil_kg) {
            oil = oil.max((a - b).abs() / largest);
        }
    }
    let blowby = (coarse.blowby_kg / fine.blowby_kg - 1.0).abs();
    (oil, blowby)
}

#[test]
fn per_cycle_oil_flows_converge_at_first_order_or_better() {
    let runs: Vec<CycleFigures> = [6, 12, 24].into_iter().map(run).collect();
    for (n, r) in [6, 12, 24].iter().zip(&runs) {
        let mg: Vec<Vec<String>> = r
            .rings
            .iter()
            .map(|ring| {
                ring.reservoir_oil_kg
                    .iter()
                    .map(|v| format!("{:+.3}", v * 1e6))
                    .collect()
            })
            .collect();
        println!(
            "{n:3} cells: blowby {:.4e} kg, oil [TOD, TID, BID, BOD] mg {mg:?}",
            r.blowby_kg
        );
    }
    let (oil_6, blowby_6) = differences(&runs[0], &runs[1]);
    let (oil_12, blowby_12) = differences(&runs[1], &runs[2]);
    let order = (oil_6 / oil_12).log2();
    println!(
        "oil: 6 -> 12 cells {oil_6:.4}, 12 -> 24 cells {oil_12:.4} of the ring's largest \
         flow, observed order {order:.2}; blowby {blowby_6:.2e}, {blowby_12:.2e}"
    );
    assert!(
        order >= 1.0,
        "observed order of the oil flows {order:.2} (differences {oil_6:.4}, {oil_12:.4})"
    );
    assert!(
        oil_12 < 0.2,
        "12 -> 24 cells: {oil_12:.4} of the ring's largest flow"
    );
    assert!(blowby_12 < 0.02, "12 -> 24 cells: blowby {blowby_12:.2e}");
}
