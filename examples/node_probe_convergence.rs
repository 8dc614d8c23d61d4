//! Probe: does the default configuration run one cycle at a given input resolution?
//! `cargo run --release --example node_probe_convergence -- 2.0 [cells]`
use ringpack::io::config::Config;
use ringpack::io::trace::load_engine_cycle;
use ringpack::run::offline::input_sample;
use ringpack::run::simulation::Simulation;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let res: f64 = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let path = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/config/hd_diesel_baseline.yaml"
    ));
    let mut cfg = Config::load(path).expect("config");
    if let Some(c) = a.get(2).and_then(|s| s.parse().ok()) {
        cfg.solver.cells_per_flank = c;
    }
    let cycle = load_engine_cycle(&cfg.engine_cycle, &cfg.base_dir).expect("cycle");
    let mut sim = Simulation::new(cfg.ring_pack.clone(), &cfg.solver);
    let n = (720.0 / res).round() as u64;
    let t = std::time::Instant::now();
    for k in 0..=n {
        if let Err(e) = sim.advance_to(input_sample(&cycle, res, k)) {
            println!(
                "res {res} cells {}: FAILED at sample {k} ({:.1} deg): {e}",
                cfg.solver.cells_per_flank,
                k as f64 * res
            );
            return;
        }
    }
    println!(
        "res {res} cells {}: OK, {n} samples in {:.2} s",
        cfg.solver.cells_per_flank,
        t.elapsed().as_secs_f64()
    );
}
