//! One whole engine cycle of the HD diesel baseline (`config/hd_diesel_baseline.yaml`) at
//! 40 cells per flank (the benchmark resolution) and a cheaper 10-cell variant.
//! Each case first runs one untimed warm-up cycle (the start-up transient); every
//! measured iteration then continues the same run by one more cycle.
//!
//! `RINGPACK_BENCH_CONFIG=FILE` benchmarks another configuration file instead.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, SamplingMode};

use ringpack::cli::{load_model, samples_per_cycle, Model};
use ringpack::run::offline::run_samples;
use ringpack::run::simulation::Simulation;

fn model(cells: usize) -> Model {
    let path = match std::env::var_os("RINGPACK_BENCH_CONFIG") {
        Some(p) => PathBuf::from(p),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("config/hd_diesel_baseline.yaml"),
    };
    match load_model(&path, &[], Some(cells)) {
        Ok(m) => m,
        Err(e) => panic!("benchmark setup ({}): {e}", path.display()),
    }
}

fn bench_cells(c: &mut Criterion, cells: usize, samples: usize, measurement_s: u64) {
    let m = model(cells);
    let interval = m.config.output.input_interval_deg;
    let per_cycle = samples_per_cycle(interval);
    let mut sim = Simulation::new(m.config.ring_pack.clone(), &m.config.solver);
    let mut next = per_cycle + 1;
    if let Err(e) = run_samples(&mut sim, &m.cycle, interval, 0..next, |_, _, _, _| {}) {
        panic!("warm-up cycle at {cells} cells: {e}");
    }
    let mut group = c.benchmark_group("hd_baseline_cycle");
    group
        .sampling_mode(SamplingMode::Flat)
        .sample_size(samples)
        .warm_up_time(Duration::from_millis(1))
        .measurement_time(Duration::from_secs(measurement_s));
    group.bench_function(format!("{cells}_cells"), |b| {
        b.iter(|| {
            let end = next + per_cycle;
            if let Err(e) = run_samples(&mut sim, &m.cycle, interval, next..end, |_, _, _, _| {}) {
                panic!("cycle at {cells} cells: {e}");
            }
            next = end;
            black_box(sim.totals.blowby_kg)
        })
    });
    group.finish();
}

fn cycle_40_cells(c: &mut Criterion) {
    bench_cells(c, 40, 10, 30);
}

fn cycle_10_cells(c: &mut Criterion) {
    bench_cells(c, 10, 10, 20);
}

criterion_group!(benches, cycle_10_cells, cycle_40_cells);
criterion_main!(benches);
