//! How far a solver setting's results are from a reference run of the same model: the
//! check behind every speed change (issue 5). Both runs see the same engine cycle; the
//! comparison is made at common crank angles and on the cycle's flow integrals.
//!
//! The criteria ([`Limits::ISSUE_5`]): ring lift within 0.5 µm, twist within 1 % of its
//! range over the cycle, every region pressure within 1 % of its peak, blowby and every
//! accumulated reservoir oil flow within 1 %. A reservoir total is compared relative to
//! the larger of its own magnitude and 5 % of the largest reservoir total of the pack, so
//! that a reservoir that barely exchanges oil is not judged on its round-off.

use super::offline::run_samples;
use super::simulation::{SimError, Simulation};
use crate::numerics::params::SolverParams;
use crate::physics::engine::EngineCycle;
use crate::physics::params::RingPackParams;
use crate::physics::system::Observation;

/// What a run is judged on: states at common crank angles and the cycle's integrals.
#[derive(Debug, Clone, PartialEq)]
pub struct CycleRecord {
    /// Crank angle of every recorded sample, deg since the start of the recorded cycle.
    pub angle_deg: Vec<f64>,
    /// Ring lift per ring and sample, m.
    pub lift_m: Vec<Vec<f64>>,
    /// Ring twist per ring and sample, rad.
    pub twist_rad: Vec<Vec<f64>>,
    /// Pressure per unknown region and sample, Pa.
    pub region_pressure_pa: Vec<Vec<f64>>,
    /// Blowby over the recorded cycle, kg.
    pub blowby_kg: f64,
    /// Oil from each reservoir over the recorded cycle, per ring [TOD, TID, BID, BOD], kg.
    pub reservoir_oil_kg: Vec<[f64; 4]>,
    /// Accepted internal steps over the recorded cycle.
    pub steps: u64,
}

/// Run `cycles` cycles (at least one) of `params` with `solver`, inputs every
/// `input_interval_deg`, and record every cycle every `record_every_deg` (a whole multiple
/// of the input interval), first cycle first. Each record starts and ends on a cycle
/// boundary; the sample on a boundary is in both records that meet there.
pub fn record_cycles(
    params: &RingPackParams,
    solver: &SolverParams,
    cycle: &EngineCycle,
    input_interval_deg: f64,
    record_every_deg: f64,
    cycles: u32,
) -> Result<Vec<CycleRecord>, SimError> {
    let per_cycle = (720.0 / input_interval_deg).round() as u64;
    let every = ((record_every_deg / input_interval_deg).round() as u64).max(1);
    let cycles = u64::from(cycles.max(1));
    let mut sim = Simulation::new(params.clone(), solver);
    let n_rings = sim.pack.layout.n_rings;
    let empty = || CycleRecord {
        angle_deg: Vec::new(),
        lift_m: vec![Vec::new(); n_rings],
        twist_rad: vec![Vec::new(); n_rings],
        region_pressure_pa: Vec::new(),
        blowby_kg: 0.0,
        reservoir_oil_kg: Vec::new(),
        steps: 0,
    };
    let keep = |rec: &mut CycleRecord, angle_deg: f64, obs: &Observation| {
        rec.angle_deg.push(angle_deg);
        for (i, r) in obs.rings.iter().enumerate() {
            rec.lift_m[i].push(r.lift_m);
            rec.twist_rad[i].push(r.twist_rad);
        }
        rec.region_pressure_pa
            .resize(obs.region_pressure_pa.len(), Vec::new());
        for (v, &p) in rec
            .region_pressure_pa
            .iter_mut()
            .zip(&obs.region_pressure_pa)
        {
            v.push(p);
        }
    };
    let mut records = Vec::with_capacity(cycles as usize);
    let mut current = empty();
    // the first sample sets the start time and state; the cycles run from it
    run_samples(&mut sim, cycle, input_interval_deg, 0..1, |_, _, _, _| {})?;
    if let Some(obs) = sim.observe() {
        keep(&mut current, 0.0, &obs);
    }
    let mut totals0 = sim.totals.clone();
    let mut steps0 = sim.stepper.stats.accepted;
    run_samples(
        &mut sim,
        cycle,
        input_interval_deg,
        1..per_cycle * cycles + 1,
        |k, _, adv, sim| {
            // 1 ..= per_cycle within the cycle that this sample ends or lies in
            let local = k - (k - 1) / per_cycle * per_cycle;
            if local.is_multiple_of(every) {
                keep(
                    &mut current,
                    local as f64 * input_interval_deg,
                    &adv.observation,
                );
            }
            if local == per_cycle {
                let t = sim.totals.since(&totals0);
                current.blowby_kg = t.blowby_kg;
                current.reservoir_oil_kg = t.reservoir_oil_kg;
                current.steps = sim.stepper.stats.accepted - steps0;
                totals0 = sim.totals.clone();
                steps0 = sim.stepper.stats.accepted;
                let mut next = empty();
                keep(&mut next, 0.0, &adv.observation);
                records.push(std::mem::replace(&mut current, next));
            }
        },
    )?;
    Ok(records)
}

/// Largest differences of a run from the reference, in the units of the criteria.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accuracy {
    /// Largest |lift - reference| over rings and samples, m.
    pub lift_m: f64,
    /// Where it is: ring index (0 = top) and crank angle, deg since the recorded cycle's start.
    pub lift_at: (usize, f64),
    /// Largest |twist - reference| over the reference twist range of the ring, max over rings.
    pub twist_of_range: f64,
    /// Where it is: ring index and crank angle, deg since the recorded cycle's start.
    pub twist_at: (usize, f64),
    /// Largest |p - reference| over the region's reference peak, max over regions.
    pub pressure_of_peak: f64,
    /// Where it is: region index (0 = groove 1, 1 = land 2, ...) and crank angle, deg.
    pub pressure_at: (usize, f64),
    /// |blowby - reference| / |reference|.
    pub blowby: f64,
    /// Largest reservoir oil error, relative as in the module docs.
    pub oil: f64,
}

/// The largest `|run - reference| / scale(reference series)` over series and samples, with
/// the series index and the angle where it is.
fn worst(
    reference: &[Vec<f64>],
    run: &[Vec<f64>],
    angle_deg: &[f64],
    scale: impl Fn(&[f64]) -> f64,
) -> (f64, (usize, f64)) {
    let mut best = (0.0, (0, angle_deg.first().copied().unwrap_or(0.0)));
    for (i, (a, b)) in reference.iter().zip(run).enumerate() {
        let s = scale(a);
        for ((x, y), &angle) in a.iter().zip(b).zip(angle_deg) {
            let d = (x - y).abs() / s;
            if d > best.0 {
                best = (d, (i, angle));
            }
        }
    }
    best
}

/// Acceptance limits for an [`Accuracy`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lift, m.
    pub lift_m: f64,
    /// Twist, fraction of range.
    pub twist_of_range: f64,
    /// Region pressures, fraction of peak.
    pub pressure_of_peak: f64,
    /// Blowby, fraction.
    pub blowby: f64,
    /// Reservoir oil, fraction.
    pub oil: f64,
}

impl Limits {
    /// The criteria of issue 5.
    pub const ISSUE_5: Limits = Limits {
        lift_m: 0.5e-6,
        twist_of_range: 0.01,
        pressure_of_peak: 0.01,
        blowby: 0.01,
        oil: 0.01,
    };
}

/// The two records do not describe the same samples.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("records differ in shape: {0}")]
pub struct ShapeError(String);

impl Accuracy {
    /// Compare `run` with `reference` (same model, same recorded angles).
    pub fn compare(reference: &CycleRecord, run: &CycleRecord) -> Result<Self, ShapeError> {
        if reference.angle_deg != run.angle_deg {
            return Err(ShapeError(format!(
                "{} vs {} recorded angles",
                reference.angle_deg.len(),
                run.angle_deg.len()
            )));
        }
        if reference.lift_m.len() != run.lift_m.len()
            || reference.region_pressure_pa.len() != run.region_pressure_pa.len()
        {
            return Err(ShapeError("different numbers of rings or regions".into()));
        }
        let range = |a: &[f64]| {
            let (lo, hi) = a
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                    (l.min(v), h.max(v))
                });
            (hi - lo).max(f64::MIN_POSITIVE)
        };
        let peak = |a: &[f64]| {
            a.iter()
                .fold(0.0f64, |p, v| p.max(v.abs()))
                .max(f64::MIN_POSITIVE)
        };
        let angles = &reference.angle_deg;
        let (lift_m, lift_at) = worst(&reference.lift_m, &run.lift_m, angles, |_| 1.0);
        let (twist_of_range, twist_at) = worst(&reference.twist_rad, &run.twist_rad, angles, range);
        let (pressure_of_peak, pressure_at) = worst(
            &reference.region_pressure_pa,
            &run.region_pressure_pa,
            angles,
            peak,
        );
        let blowby = (run.blowby_kg - reference.blowby_kg).abs()
            / reference.blowby_kg.abs().max(f64::MIN_POSITIVE);
        let largest = reference
            .reservoir_oil_kg
            .iter()
            .flatten()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let floor = (0.05 * largest).max(f64::MIN_POSITIVE);
        let oil = reference
            .reservoir_oil_kg
            .iter()
            .flatten()
            .zip(run.reservoir_oil_kg.iter().flatten())
            .fold(0.0f64, |m, (a, b)| {
                m.max((a - b).abs() / a.abs().max(floor))
            });
        Ok(Self {
            lift_m,
            lift_at,
            twist_of_range,
            twist_at,
            pressure_of_peak,
            pressure_at,
            blowby,
            oil,
        })
    }

    /// Whether every difference is within `limits`.
    pub fn within(&self, limits: &Limits) -> bool {
        self.lift_m <= limits.lift_m
            && self.twist_of_range <= limits.twist_of_range
            && self.pressure_of_peak <= limits.pressure_of_peak
            && self.blowby <= limits.blowby
            && self.oil <= limits.oil
    }

    /// The five differences on one line, in the units of [`Accuracy::render`], each
    /// marked `*` where it is beyond `limits`.
    pub fn row(&self, limits: &Limits) -> String {
        let mark = |ok: bool| if ok { ' ' } else { '*' };
        format!(
            "{:>10.3}{} {:>10.3} %{} {:>10.3} %{} {:>7.3} %{} {:>7.3} %{}",
            self.lift_m * 1e6,
            mark(self.lift_m <= limits.lift_m),
            self.twist_of_range * 100.0,
            mark(self.twist_of_range <= limits.twist_of_range),
            self.pressure_of_peak * 100.0,
            mark(self.pressure_of_peak <= limits.pressure_of_peak),
            self.blowby * 100.0,
            mark(self.blowby <= limits.blowby),
            self.oil * 100.0,
            mark(self.oil <= limits.oil),
        )
    }

    /// One line per criterion: the difference, the limit and whether it is met.
    pub fn render(&self, limits: &Limits) -> String {
        let line = |name: &str, v: String, l: String, ok: bool| {
            format!(
                "  {name:<24} {v:>12}   (limit {l}) {}\n",
                if ok { "ok" } else { "EXCEEDED" }
            )
        };
        // where a criterion's largest difference is
        let place =
            |what: String, angle_deg: f64| format!("    (largest {what}, {angle_deg:.1} deg)\n");
        let mut s = String::new();
        s += &line(
            "ring lift",
            format!("{:.3} um", self.lift_m * 1e6),
            format!("{:.1} um", limits.lift_m * 1e6),
            self.lift_m <= limits.lift_m,
        );
        s += &place(format!("at ring {}", self.lift_at.0 + 1), self.lift_at.1);
        s += &line(
            "twist / range",
            format!("{:.3} %", self.twist_of_range * 100.0),
            format!("{:.0} %", limits.twist_of_range * 100.0),
            self.twist_of_range <= limits.twist_of_range,
        );
        s += &place(format!("at ring {}", self.twist_at.0 + 1), self.twist_at.1);
        s += &line(
            "region pressure / peak",
            format!("{:.3} %", self.pressure_of_peak * 100.0),
            format!("{:.0} %", limits.pressure_of_peak * 100.0),
            self.pressure_of_peak <= limits.pressure_of_peak,
        );
        s += &place(
            format!(
                "in {}",
                crate::physics::layout::region_name(self.pressure_at.0)
            ),
            self.pressure_at.1,
        );
        s += &line(
            "blowby",
            format!("{:.3} %", self.blowby * 100.0),
            format!("{:.0} %", limits.blowby * 100.0),
            self.blowby <= limits.blowby,
        );
        s += &line(
            "reservoir oil",
            format!("{:.3} %", self.oil * 100.0),
            format!("{:.0} %", limits.oil * 100.0),
            self.oil <= limits.oil,
        );
        s
    }
}

/// The reference settings for `solver`: the same model resolution, ESDIRK4 with a local
/// error tolerance of 1e-8 on every unknown, steps of at most 0.05 deg, Newton to 1e-11
/// with a fresh Jacobian on every iteration.
///
/// Until 2026-12-18 the reference was BDF2 at 1e-7. On the second cycle at 40 cells that
/// reference was 2.98 % of the oil control ring's twist range from this one (at its
/// bounce after firing TDC), and BDF2 at 1e-8 2.24 % from it, while ESDIRK4 at 1e-9 is
/// 0.016 % from this one (`ringpack bench --reference-scheme`, BENCHMARKS.md,
/// "Accuracy"). This one also takes a fifth of BDF2's steps.
pub fn reference_solver(solver: &SolverParams) -> SolverParams {
    SolverParams {
        max_step_deg: 0.05,
        min_step_deg: solver.min_step_deg.min(1e-6),
        newton_tolerance: 1e-11,
        max_newton_iterations: solver.max_newton_iterations.max(20),
        time_scheme: crate::numerics::params::TimeScheme::Esdirk4,
        local_error_tolerance: 1e-8,
        flank_pressure_error_factor: 1.0,
        jacobian_reuse: false,
        ..solver.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(lift: f64, p: f64, blowby: f64, oil: f64) -> CycleRecord {
        CycleRecord {
            angle_deg: vec![0.0, 1.0, 2.0],
            lift_m: vec![vec![0.0, lift, 1e-5]],
            twist_rad: vec![vec![0.0, 1e-3, 2e-3]],
            region_pressure_pa: vec![vec![1e5, p, 2e5]],
            blowby_kg: blowby,
            reservoir_oil_kg: vec![[oil, 1.0, 0.0, 1e-9]],
            steps: 3,
        }
    }

    #[test]
    fn compares_each_criterion_in_its_own_units() {
        let r = rec(5e-6, 3e5, 1.0, 2.0);
        let a = Accuracy::compare(&r, &rec(5.4e-6, 3.03e5, 1.02, 2.0)).unwrap();
        assert!((a.lift_m - 0.4e-6).abs() < 1e-12);
        assert_eq!(a.lift_at, (0, 1.0));
        assert!((a.pressure_of_peak - 0.01).abs() < 1e-9, "{a:?}");
        assert_eq!(a.pressure_at, (0, 1.0));
        assert!((a.blowby - 0.02).abs() < 1e-12);
        assert_eq!(a.twist_of_range, 0.0);
        assert!(!a.within(&Limits::ISSUE_5), "blowby 2 % is outside");
        assert!(Accuracy::compare(&r, &r).unwrap().within(&Limits::ISSUE_5));
        // where the twist differs: ring 0 at the last sample, relative to its 2e-3 range
        let mut t = r.clone();
        t.twist_rad[0][2] = 2.1e-3;
        let a = Accuracy::compare(&r, &t).unwrap();
        assert!((a.twist_of_range - 0.05).abs() < 1e-9);
        assert_eq!(a.twist_at, (0, 2.0));
    }

    #[test]
    fn a_reservoir_that_barely_flows_is_judged_against_the_pack() {
        let r = rec(0.0, 1e5, 1.0, 2.0);
        let mut b = r.clone();
        b.reservoir_oil_kg[0][3] = 2e-9; // 100 % of a negligible reservoir
        assert!(Accuracy::compare(&r, &b).unwrap().oil < 1e-7);
        b.reservoir_oil_kg[0][0] = 2.03; // 1.5 % of the largest
        assert!((Accuracy::compare(&r, &b).unwrap().oil - 0.015).abs() < 1e-9);
    }

    #[test]
    fn a_row_marks_what_is_beyond_the_limits() {
        let r = rec(5e-6, 3e5, 1.0, 2.0);
        let a = Accuracy::compare(&r, &rec(5.4e-6, 3.03e5, 1.02, 2.0)).unwrap();
        let row = a.row(&Limits::ISSUE_5);
        // lift 0.4 um and pressure 1 % are within, blowby 2 % is not
        assert_eq!(row.matches('*').count(), 1, "{row}");
        assert!(row.contains("2.000 %*"), "{row}");
        assert!(row.contains("0.400 "), "{row}");
    }

    #[test]
    fn refuses_records_of_different_samples() {
        let mut b = rec(0.0, 1e5, 1.0, 2.0);
        b.angle_deg.pop();
        assert!(Accuracy::compare(&rec(0.0, 1e5, 1.0, 2.0), &b).is_err());
    }
}
