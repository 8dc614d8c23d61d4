//! Closed-form check of the ring dynamics (thesis eqs. 2.20f-h): a ring floating in a dry
//! groove, with the same pressure in every region and the piston at rest, released with a
//! twist offset, swings at the natural frequency of its section, `omega = sqrt(T / I)`
//! (`T` the torsional stiffness of eq. 2.24, `I` the moment of inertia about the
//! centroid, both per unit circumference).
//!
//! Why this matters beyond the physics: these are 5.6-9.1 kHz modes for the HD baseline's
//! rings (periods of 1.2-1.9 crank degrees at 1800 rpm), damped only by the gas and oil in
//! the flank clearances. They ring after every ring transition, and resolving them is what
//! sets the step count and the twist accuracy of a cycle (BENCHMARKS.md, "What limits the
//! step").
//!
//! Setup: the HD baseline's pack at 10 cells, every reservoir dry and no groove oil, the
//! cylinder at crankcase pressure, piston velocity and acceleration zero (so no inertia and
//! no friction), every ring at mid-clearance. The run is the model's own coupled system
//! with its own stepper; the twist equilibrium includes the running-face moment of the
//! ring tension (`y_c N`, zero for a mid-height contact) and the flank gas, so the period is
//! measured about the mean of the swing.

use std::path::Path;

use ringpack::io::config::Config;
use ringpack::numerics::params::SolverParams;
use ringpack::run::simulation::{InputSample, Simulation};

/// Crank angle step of the input samples, deg.
const SAMPLE_DEG: f64 = 0.01;
/// Twist offset at release, rad.
const OFFSET_RAD: f64 = 1.0e-3;

/// The HD baseline with dry grooves, and its crank speed, rad/s.
fn dry_pack() -> (Config, f64) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/hd_diesel_baseline.yaml");
    let mut cfg = Config::load(&path).unwrap_or_else(|e| panic!("{e}"));
    for r in &mut cfg.ring_pack.rings {
        r.initial_groove_oil_fill = 0.0;
        r.reservoirs.tod_m = 0.0;
        r.reservoirs.tid_m = 0.0;
        r.reservoirs.bid_m = 0.0;
        r.reservoirs.bod_m = 0.0;
    }
    let omega = cfg.engine_cycle.engine.omega_rad_per_s();
    (cfg, omega)
}

fn sample(k: u64, omega: f64, p: f64) -> InputSample {
    let angle = (k as f64 * SAMPLE_DEG).to_radians();
    InputSample {
        time_s: angle / omega,
        crank_angle_rad: angle,
        engine_speed_rad_per_s: omega,
        cylinder_pressure_pa: p,
        piston_velocity_m_per_s: 0.0,
        piston_acceleration_m_per_s2: 0.0,
    }
}

/// Twist of every ring at every sample after release, rad, and the sample interval, s.
fn swing(cells: usize, samples: u64) -> (Simulation, Vec<Vec<f64>>, f64) {
    let (cfg, omega) = dry_pack();
    let solver = SolverParams {
        cells_per_flank: cells,
        max_step_deg: SAMPLE_DEG,
        local_error_tolerance: 1e-7,
        newton_tolerance: 1e-11,
        ..cfg.solver.clone()
    };
    let p = cfg.ring_pack.crankcase_pressure_pa;
    let mut sim = Simulation::new(cfg.ring_pack.clone(), &solver);
    sim.advance_to(sample(0, omega, p)).expect("first sample");
    let l = sim.pack.layout.clone();
    for (i, g) in sim.pack.rings.iter().enumerate() {
        sim.state[l.lift(i)] = 0.5 * g.axial_clearance_m;
        sim.state[l.twist(i)] = g.static_twist_rad + OFFSET_RAD;
    }
    let mut twist = vec![Vec::new(); l.n_rings];
    for k in 1..=samples {
        let adv = sim
            .advance_to(sample(k, omega, p))
            .unwrap_or_else(|e| panic!("sample {k}: {e}"));
        for (i, r) in adv.observation.rings.iter().enumerate() {
            twist[i].push(r.twist_rad);
        }
    }
    let dt = SAMPLE_DEG.to_radians() / omega;
    (sim, twist, dt)
}

/// Mean period of a decaying oscillation, s, from its upward crossings of the mean
/// (linearly interpolated between samples), and the number of whole periods seen.
fn period(x: &[f64], dt: f64) -> (f64, usize) {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let ups: Vec<f64> = x
        .windows(2)
        .enumerate()
        .filter(|(_, w)| w[0] < mean && w[1] >= mean)
        .map(|(k, w)| (k as f64 + (mean - w[0]) / (w[1] - w[0])) * dt)
        .collect();
    let n = ups.len().saturating_sub(1);
    assert!(n >= 3, "only {} upward crossings", ups.len());
    ((ups[n] - ups[0]) / n as f64, n)
}

/// Damping ratio from the logarithmic decrement of the peak-to-peak swing between the
/// first and the `n`-th period (`per` samples per period).
fn damping_ratio(x: &[f64], per: f64, n: usize) -> f64 {
    let swing = |k: usize| {
        let w = &x[(k as f64 * per) as usize..((k + 1) as f64 * per) as usize];
        let (lo, hi) = w
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &a| {
                (l.min(a), h.max(a))
            });
        hi - lo
    };
    let delta = (swing(0) / swing(n - 1)).ln() / (n - 1) as f64;
    delta / (2.0 * std::f64::consts::PI)
}

#[test]
fn a_released_ring_swings_at_the_natural_frequency_of_its_section() {
    // 12 crank degrees: 6-10 periods of every ring
    let (sim, twist, dt) = swing(10, (12.0 / SAMPLE_DEG) as u64);
    for (i, g) in sim.pack.rings.iter().enumerate() {
        let closed = 2.0
            * std::f64::consts::PI
            * (g.inertia_per_length_kg_m / g.torsional_stiffness_n_per_rad).sqrt();
        let (measured, n) = period(&twist[i], dt);
        let rel = measured / closed - 1.0;
        let zeta = damping_ratio(&twist[i], measured / dt, n);
        println!(
            "ring {i}: period {:.3} us measured over {n} periods, {:.3} us closed form \
             ({:+.4} %), damping ratio {zeta:.2e}",
            measured * 1e6,
            closed * 1e6,
            rel * 100.0,
        );
        assert!(
            rel.abs() < 0.01,
            "ring {i}: period {measured} s against sqrt(I/T) 2 pi = {closed} s"
        );
        // a dry groove barely damps the swing (measured 1.4e-4 to 1.4e-3, the same to two
        // digits with BDF2 and with TR-BDF2: the flank gas's damping, not the scheme's)
        assert!(zeta > 0.0 && zeta < 0.01, "ring {i}: damping ratio {zeta}");
    }
}
