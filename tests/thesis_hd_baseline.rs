//! Thesis behaviour on the HD diesel baseline (Jia 2009, section 3.1), last of three
//! cycles at the configured 40 cells per flank.
//!
//! Each finding is its own test so that one that the model does not reproduce shows up as
//! such. Two are not reproduced with the documented baseline geometry and are marked
//! `#[ignore]` with the reason; run them with `cargo test --release -- --ignored`. The
//! investigation is written up in `docs/model.md` ("Thesis findings") and on issue 2. The
//! thresholds are the issue's, not tuned.

use ringpack::io::config::Config;
use ringpack::io::trace::load_engine_cycle;
use ringpack::run::offline::run_cycles;
use ringpack::run::simulation::Simulation;
use std::path::Path;
use std::sync::OnceLock;

/// Extremes over the last cycle.
#[derive(Debug)]
struct LastCycle {
    cylinder_peak_pa: f64,
    groove1_peak_pa: f64,
    land2_peak_pa: f64,
    top_lower_mid_max_m: f64,
    second_upper_mid_min_m: f64,
    second_axial_clearance_m: f64,
}

fn last_cycle() -> &'static LastCycle {
    static RUN: OnceLock<LastCycle> = OnceLock::new();
    RUN.get_or_init(|| {
        let cfg = Config::load(Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/config/hd_diesel_baseline.yaml"
        )))
        .expect("the baseline config loads");
        let cycle =
            load_engine_cycle(&cfg.engine_cycle, &cfg.base_dir).expect("the baseline cycle builds");
        let mut sim = Simulation::new(cfg.ring_pack.clone(), &cfg.solver);
        let interval = cfg.output.input_interval_deg;
        let per_cycle = (720.0 / interval).round() as u64;
        let mut out = LastCycle {
            cylinder_peak_pa: 0.0,
            groove1_peak_pa: 0.0,
            land2_peak_pa: 0.0,
            top_lower_mid_max_m: f64::MIN,
            second_upper_mid_min_m: f64::MAX,
            second_axial_clearance_m: sim.pack.rings[1].axial_clearance_m,
        };
        run_cycles(&mut sim, &cycle, interval, 3, |k, s, a, _| {
            if k < 2 * per_cycle {
                return;
            }
            let o = &a.observation;
            out.cylinder_peak_pa = out.cylinder_peak_pa.max(s.cylinder_pressure_pa);
            out.groove1_peak_pa = out.groove1_peak_pa.max(o.region_pressure_pa[0]);
            out.land2_peak_pa = out.land2_peak_pa.max(o.region_pressure_pa[1]);
            out.top_lower_mid_max_m = out.top_lower_mid_max_m.max(o.rings[0].mid_clearance_m[1]);
            out.second_upper_mid_min_m = out
                .second_upper_mid_min_m
                .min(o.rings[1].mid_clearance_m[0]);
        })
        .expect("three cycles of the baseline run");
        eprintln!("{out:?}");
        out
    })
}

/// "The pressure inside the 1st ring groove is basically the same as the cylinder
/// pressure" (3.1.4): the groove-1 peak is within 5 % of the cylinder peak.
#[test]
fn groove_1_pressure_peaks_with_the_cylinder() {
    let r = last_cycle();
    let rel = (r.groove1_peak_pa - r.cylinder_peak_pa).abs() / r.cylinder_peak_pa;
    assert!(
        rel < 0.05,
        "groove 1 peak {} Pa vs cylinder {} Pa",
        r.groove1_peak_pa,
        r.cylinder_peak_pa
    );
}

/// "The pressures on the 2nd piston land ... are much lower" (3.1.4): the land-2 peak
/// stays below half of the cylinder peak.
#[test]
fn second_land_peak_is_below_half_the_cylinder_peak() {
    let r = last_cycle();
    assert!(r.land2_peak_pa < 0.5 * r.cylinder_peak_pa, "{r:?}");
}

/// "The top ring stays in the vicinity of the lower flank over the entire cycle" (3.1.1,
/// zenith under 6 µm): mid-flank lower clearance below 10 µm over the whole cycle.
#[test]
#[ignore = "not reproduced: with the cylinder model's pressure the top ring stays within 1.5 µm \
            of its lower flank through blowdown, then lifts to its upper flank (157 µm) near \
            gas-exchange TDC (700-710 deg), where inertia beats the hold-down of cylinder 2.7 bar \
            over land 2 at 1.6 bar; see docs/cylinder.md"]
fn top_ring_stays_near_its_lower_flank() {
    let r = last_cycle();
    assert!(r.top_lower_mid_max_m < 10e-6, "{r:?}");
}

/// "The 2nd ring moves up and down inside the groove" (3.1.3): its upper clearance falls
/// below 10 % of its axial clearance at some crank angle.
#[test]
#[ignore = "not reproduced at 40 cells: with the cylinder model's pressure the second ring's \
            upper clearance stays above 73.6 µm (the threshold is 8.0 µm, 10 % of 80 µm); see \
            docs/model.md"]
fn second_ring_leaves_its_lower_flank() {
    let r = last_cycle();
    assert!(
        r.second_upper_mid_min_m < 0.1 * r.second_axial_clearance_m,
        "{r:?}"
    );
}
