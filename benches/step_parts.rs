//! The parts of one Newton iteration of the HD diesel baseline
//! (`config/hd_diesel_baseline.yaml`) at 40 cells per flank, each timed on its own at one
//! state: the model run from the start to 380 deg of its second cycle (20 deg after
//! firing TDC, the rings moving), with an ESDIRK4 stage's matrix weight of 2 us.
//!
//! - `residual`: one residual-only evaluation (a chord iteration's);
//! - `residual_and_jacobian`: one evaluation with the Jacobian written into the bordered
//!   solver's storage (a fresh Newton iteration's);
//! - `scales`: the unknowns' and rows' scales (once per Newton solve);
//! - `factorise`: the bordered block-band factorisation of that Jacobian (timed on a copy
//!   of the written matrix each time; the copy is not timed);
//! - `solve`: one right-hand side through the factors (the residual copied in first,
//!   `n` values, timed with it).
//!
//! Whole cycles are in `benches/cycle.rs`; these are for comparing changes to one part,
//! where a whole cycle's noise (BENCHMARKS.md) hides a few per cent.
//! `RINGPACK_BENCH_CONFIG=FILE` benchmarks another configuration file instead.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};

use ringpack::cli::{load_model, samples_per_cycle};
use ringpack::numerics::bordered::BorderedLu;
use ringpack::physics::assembly::{NoJacobian, PatternRecorder};
use ringpack::physics::system::{Boundary, StepSystem};
use ringpack::run::offline::run_samples;
use ringpack::run::simulation::Simulation;

/// Crank angle of the state, deg into the second cycle.
const AT_DEG: f64 = 380.0;
/// Weight of the fluxes in the step, s (an ESDIRK4 stage's `gamma h` at a typical step).
const WEIGHT_S: f64 = 2e-6;

fn step_parts(c: &mut Criterion) {
    let path = match std::env::var_os("RINGPACK_BENCH_CONFIG") {
        Some(p) => PathBuf::from(p),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("config/hd_diesel_baseline.yaml"),
    };
    let m = match load_model(&path, &[], Some(40)) {
        Ok(m) => m,
        Err(e) => panic!("benchmark setup ({}): {e}", path.display()),
    };
    let interval = m.config.output.input_interval_deg;
    let per_cycle = samples_per_cycle(interval);
    let end = per_cycle + (AT_DEG / interval).round() as u64 + 1;
    let mut sim = Simulation::new(m.config.ring_pack.clone(), &m.config.solver);
    if let Err(e) = run_samples(&mut sim, &m.cycle, interval, 0..end, |_, _, _, _| {}) {
        panic!("running to {AT_DEG} deg: {e}");
    }
    let Some(s) = sim.last_sample().copied() else {
        panic!("no sample after running to {AT_DEG} deg");
    };
    let bc = Boundary {
        cylinder_pressure_pa: s.cylinder_pressure_pa,
        piston_velocity_m_per_s: s.piston_velocity_m_per_s,
        piston_acceleration_m_per_s2: s.piston_acceleration_m_per_s2,
    };
    let pack = &sim.pack;
    let y = sim.state.clone();
    let n = y.len();
    let mut sys = StepSystem::new(pack, &y, WEIGHT_S, bc);
    let mut r = vec![0.0; n];
    let mut rec = PatternRecorder::default();
    sys.eval(&y, &mut r, &mut rec)
        .expect("evaluation at the state");
    let mut lu = match BorderedLu::new(n, &pack.flank_blocks(), &rec.entries) {
        Ok(lu) => lu,
        Err(e) => panic!("bordered solver: {e}"),
    };
    let mut u = vec![0.0; n];
    let mut s_rows = vec![0.0; n];
    pack.scales_into(WEIGHT_S, &y, &mut u, &mut s_rows);
    let s_inv: Vec<f64> = s_rows.iter().map(|v| 1.0 / v).collect();
    lu.set_scales(&s_inv, &u);

    let mut group = c.benchmark_group("hd_baseline_40_cells_step_parts");
    group
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    group.bench_function("residual", |b| {
        b.iter(|| {
            sys.eval(black_box(&y), &mut r, &mut NoJacobian)
                .expect("evaluation");
            black_box(r[0])
        })
    });
    group.bench_function("residual_and_jacobian", |b| {
        b.iter(|| {
            let mut w = lu.writer();
            sys.eval(black_box(&y), &mut r, &mut w).expect("evaluation");
            black_box(r[0])
        })
    });
    group.bench_function("scales", |b| {
        b.iter(|| {
            pack.scales_into(WEIGHT_S, black_box(&y), &mut u, &mut s_rows);
            black_box(s_rows[0])
        })
    });
    // the matrix written (whichever benches ran above), then copies of it
    {
        let mut w = lu.writer();
        sys.eval(&y, &mut r, &mut w).expect("evaluation");
    }
    let written = lu.clone();
    group.bench_function("factorise", |b| {
        b.iter_batched_ref(
            || written.clone(),
            |lu| lu.factorise().expect("factorisation"),
            BatchSize::SmallInput,
        )
    });
    lu.factorise().expect("factorisation");
    let rhs: Vec<f64> = r.iter().zip(&s_inv).map(|(v, si)| -v * si).collect();
    let mut x = rhs.clone();
    group.bench_function("solve", |b| {
        b.iter(|| {
            x.copy_from_slice(&rhs);
            lu.solve_in_place(&mut x).expect("solve");
            black_box(x[0])
        })
    });
    group.finish();
}

criterion_group!(benches, step_parts);
criterion_main!(benches);
