//! Bounded groove oil (`rings.<ring>.inner_reservoirs_follow_groove_oil: true`,
//! `docs/model.md`, "Bounded groove oil"): a groove fed past its volume stays at most full,
//! a draining groove stops at empty, and the same cases with the thesis' fixed inner
//! reservoirs leave the groove-back volume (so that the bounds are what keeps them in).

use std::path::Path;

use ringpack::io::config::Config;
use ringpack::io::trace::load_engine_cycle;
use ringpack::run::offline::input_sample;
use ringpack::run::simulation::Simulation;

/// Control volumes per flank: fewer than the example files' 40, enough for the bounds.
const CELLS: usize = 20;

/// Run `cycles` cycles of `config/si_500mbar_firing.yaml` with the top ring's reservoirs
/// `[tod, tid, bid, bod]` (m), initial fill `fill` and inner reservoirs following the
/// groove oil or not: the top groove's smallest and largest fill over the run, its
/// overflow (kg) and the run's oil balance error.
fn top_groove(res: [f64; 4], fill: f64, follow: bool, cycles: u64) -> (f64, f64, f64, f64) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/si_500mbar_firing.yaml");
    let mut cfg = Config::load(&path).unwrap_or_else(|e| panic!("{e}"));
    cfg.solver.cells_per_flank = CELLS;
    let top = &mut cfg.ring_pack.rings[0];
    assert!(
        top.inner_reservoirs_follow_groove_oil,
        "the example file's setting"
    );
    top.inner_reservoirs_follow_groove_oil = follow;
    top.initial_groove_oil_fill = fill;
    (
        top.reservoirs.tod_m,
        top.reservoirs.tid_m,
        top.reservoirs.bid_m,
        top.reservoirs.bod_m,
    ) = (res[0], res[1], res[2], res[3]);
    let cycle = load_engine_cycle(&cfg.engine_cycle, &cfg.base_dir).expect("engine cycle");
    let interval = cfg.output.input_interval_deg;
    let samples = (cycles as f64 * 720.0 / interval).round() as u64;
    let mut sim = Simulation::new(cfg.ring_pack.clone(), &cfg.solver);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut last = None;
    for k in 0..=samples {
        let adv = sim
            .advance_to(input_sample(&cycle, interval, k))
            .unwrap_or_else(|e| panic!("sample {k}: {e}"));
        let f = adv.observation.rings[0].groove_oil_fill;
        lo = lo.min(f);
        hi = hi.max(f);
        last = Some(adv.observation);
    }
    let oil = sim.oil_balance_rel_error(&last.expect("ran"));
    (lo, hi, sim.totals.groove_overflow_kg[0], oil)
}

/// Thesis Table 4-7 (40-40-40-40 um, IOFG1 90 %): the flooded reservoirs push oil into
/// the top groove. Bounded, its fill stays at most 1 and the excess overflows; with fixed
/// reservoirs the same supplies overfill it.
#[test]
fn a_groove_fed_past_its_volume_stays_at_most_full() {
    let flooded = [40e-6; 4];
    let (lo, hi, over, oil) = top_groove(flooded, 0.9, true, 2);
    println!("bounded: fill {lo:.4} .. {hi:.4}, overflow {over:.3e} kg, oil balance {oil:.2e}");
    assert!(hi <= 1.0, "fill {hi}");
    assert!(lo >= 0.0, "fill {lo}");
    assert!(
        over > 0.0,
        "no overflow: the case does not feed the groove past its volume"
    );
    assert!(oil < 1e-9, "oil balance {oil:e}");
    let (_, hi_fixed, over_fixed, _) = top_groove(flooded, 0.9, false, 2);
    println!("fixed: largest fill {hi_fixed:.4}");
    assert_eq!(over_fixed, 0.0);
    assert!(
        hi_fixed > 1.0,
        "fixed reservoirs kept the fill at {hi_fixed}"
    );
}

/// A groove with little oil whose inner reservoirs feed flooded flanks (10-40-40-10 um,
/// IOFG1 5 %): bounded, the inner reservoirs dry out as the oil goes and the fill stops at
/// empty; with fixed reservoirs the flanks draw the inventory below 0.
#[test]
fn a_draining_groove_stops_at_empty() {
    let draining = [10e-6, 40e-6, 40e-6, 10e-6];
    let (lo, hi, _, oil) = top_groove(draining, 0.05, true, 2);
    println!("bounded: fill {lo:.5} .. {hi:.4}, oil balance {oil:.2e}");
    assert!(lo >= 0.0, "fill {lo}");
    assert!(hi <= 1.0, "fill {hi}");
    assert!(oil < 1e-9, "oil balance {oil:e}");
    let (lo_fixed, _, _, _) = top_groove(draining, 0.05, false, 2);
    println!("fixed: smallest fill {lo_fixed:.4}");
    assert!(
        lo_fixed < 0.0,
        "fixed reservoirs kept the fill at {lo_fixed}"
    );
}
