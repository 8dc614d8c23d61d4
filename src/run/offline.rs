//! Offline runs: sample an [`EngineCycle`] at a fixed crank-angle interval and feed the
//! samples to a [`Simulation`], exactly as the ROS node feeds its topic samples.

use super::simulation::{Advance, InputSample, SimError, Simulation};
use crate::physics::engine::{CycleSample, EngineCycle};

/// The instant of sample `k`, ns since the start: `k` intervals of `interval_deg` at the
/// cycle's speed, rounded to whole nanoseconds (what a ROS stamp carries).
pub fn sample_nanos(cycle: &EngineCycle, interval_deg: f64, k: u64) -> i64 {
    let dt = interval_deg.to_radians() / cycle.omega_rad_per_s();
    (k as f64 * dt * 1e9).round() as i64
}

/// The input sample at crank-angle index `k` (0 at the cycle's start angle), at the
/// nanosecond instant of [`sample_nanos`]: the scripted publisher stamps its messages
/// with the same instants, so `ringpack simulate` and the node see identical inputs.
pub fn input_sample(cycle: &EngineCycle, interval_deg: f64, k: u64) -> InputSample {
    to_input(&cycle.sample(sample_nanos(cycle, interval_deg, k) as f64 * 1e-9))
}

/// An engine-cycle sample as a model input.
pub fn to_input(s: &CycleSample) -> InputSample {
    InputSample {
        time_s: s.time_s,
        crank_angle_rad: s.crank_angle_rad,
        engine_speed_rad_per_s: s.engine_speed_rad_per_s,
        cylinder_pressure_pa: s.cylinder_pressure_pa,
        piston_velocity_m_per_s: s.piston.velocity_m_per_s,
        piston_acceleration_m_per_s2: s.piston.acceleration_m_per_s2,
    }
}

/// Run `cycles` whole cycles sampled every `interval_deg`, calling `on_sample(k, sample,
/// advance)` after each sample (including the first, at k = 0).
pub fn run_cycles(
    sim: &mut Simulation,
    cycle: &EngineCycle,
    interval_deg: f64,
    cycles: u32,
    mut on_sample: impl FnMut(u64, &InputSample, &Advance, &Simulation),
) -> Result<(), SimError> {
    let per_cycle = (720.0 / interval_deg).round() as u64;
    for k in 0..=per_cycle * cycles as u64 {
        let s = input_sample(cycle, interval_deg, k);
        let adv = sim.advance_to(s)?;
        on_sample(k, &s, &adv, sim);
    }
    Ok(())
}

/// Feed the samples with indices in `range` (k = 0 at the cycle's start angle) to `sim`,
/// calling `on_sample(k, sample, advance, sim)` after each. Lets a caller continue a run
/// cycle by cycle (e.g. a warm-up cycle, then timed cycles).
pub fn run_samples(
    sim: &mut Simulation,
    cycle: &EngineCycle,
    interval_deg: f64,
    range: std::ops::Range<u64>,
    mut on_sample: impl FnMut(u64, &InputSample, &Advance, &Simulation),
) -> Result<(), SimError> {
    for k in range {
        let s = input_sample(cycle, interval_deg, k);
        let adv = sim.advance_to(s)?;
        on_sample(k, &s, &adv, sim);
    }
    Ok(())
}
