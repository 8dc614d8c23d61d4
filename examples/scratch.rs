use ringpack::numerics::params::SolverParams;
use ringpack::physics::engine::*;
use ringpack::physics::fixtures::hd_diesel_pack;
use ringpack::run::offline::run_cycles;
use ringpack::run::simulation::Simulation;
fn main() {
    let sc = SliderCrank {
        bore_m: 0.14,
        stroke_m: 0.169,
        rod_length_m: 0.262,
        pin_offset_m: 0.0,
    };
    let sp = SyntheticPressure {
        mode: PressureMode::Firing,
        intake_pressure_pa: 2.8e5,
        exhaust_pressure_pa: 2.5e5,
        peak_pressure_pa: 1.8e7,
        compression_ratio: 17.0,
        combustion_start_deg: -5.0,
        combustion_duration_deg: 60.0,
        wiebe_a: 5.0,
        wiebe_m: 2.0,
        polytropic_exponent: 1.35,
    };
    let cycle = EngineCycle::new(
        PressureSource::synthetic(&sp, &sc).unwrap(),
        KinematicsSource::SliderCrank(sc),
        1800.0,
    )
    .unwrap();
    let cells: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(20);
    let solver = SolverParams {
        cells_per_flank: cells,
        max_step_deg: 0.25,
        min_step_deg: 1e-5,
        newton_tolerance: 1e-8,
        max_newton_iterations: 12,
    };
    let mut sim = Simulation::new(hd_diesel_pack(), &solver);
    let t = std::time::Instant::now();
    let mut tl = std::time::Instant::now();
    let r = run_cycles(&mut sim, &cycle, 0.25, 3, |k, s, a, sim| {
        if k % 2880 == 0 {
            println!(
                "CYCLE {} t {:?} {:?} {:?}",
                k / 2880,
                tl.elapsed(),
                sim.stepper.stats,
                sim.stepper.newton.stats
            );
            tl = std::time::Instant::now();
        }
        if k % 40 == 0 && std::env::var_os("V").is_some() {
            let o = &a.observation;
            let r0 = &o.rings[0];
            let r1 = &o.rings[1];
            println!("{:6.1} pcyl {:8.3} bar  p: {} | lift1 {:6.2} um tw {:8.2e} lift2 {:6.2} um steps {} rej {} it {}",
                s.crank_angle_rad.to_degrees(), s.cylinder_pressure_pa/1e5,
                o.region_pressure_pa.iter().map(|p| format!("{:7.3}", p/1e5)).collect::<Vec<_>>().join(" "),
                r0.mid_clearance_m[1]*1e6, r0.twist_rad, r1.mid_clearance_m[1]*1e6, a.steps, sim.stepper.stats.rejected, sim.stepper.newton.stats.iterations);
        }
    });
    println!("{:?} in {:?}", r.err(), t.elapsed());
    println!("{:?} {:?}", sim.stepper.stats, sim.stepper.newton.stats);
    if let Some(o) = sim.observe() {
        println!(
            "gas err {:e} oil err {:e}",
            sim.gas_balance_rel_error(&o),
            sim.oil_balance_rel_error(&o)
        );
    }
}
