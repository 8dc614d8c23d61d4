//! How far a solver setting's per-cycle outputs are from a reference converged in space
//! and in time: the check behind every speed or resolution change.
//!
//! Every run sees the same engine cycle, sampled at the same input interval; each cycle's
//! engineering outputs ([`CycleFigures`]) are compared under [`Limits::ENGINEERING`] (1 %
//! of each figure, oil 2 % of the ring's largest reservoir flow, angles 1 deg, lifts 1 %
//! but at least 0.1 µm; [`super::figures`]). The reference is [`reference_solver`] (the
//! time error) at a multiple of the configured cell count (the space error). Its own
//! error is shown by two more runs, the reference refined once more in time (a tenth of
//! its local error tolerance) and once more in space (twice its cells): the larger of the
//! reference's differences from the two is reported as the reference's own error, figure
//! by figure.

use super::figures::{compare, larger_errors, Comparison, CycleFigures, FigureRecorder, Limits};
use super::offline::run_samples;
use super::simulation::{SimError, Simulation};
use crate::numerics::params::SolverParams;
use crate::physics::engine::EngineCycle;
use crate::physics::params::RingPackParams;

/// Run `cycles` cycles (at least one) of `params` with `solver`, inputs every
/// `input_interval_deg`, and return every cycle's figures, first cycle first. The sample
/// on a cycle boundary ends one cycle and starts the next.
pub fn record_cycles(
    params: &RingPackParams,
    solver: &SolverParams,
    cycle: &EngineCycle,
    input_interval_deg: f64,
    cycles: u32,
) -> Result<Vec<CycleFigures>, SimError> {
    let per_cycle = (720.0 / input_interval_deg).round() as u64;
    let cycles = u64::from(cycles.max(1));
    let mut sim = Simulation::new(params.clone(), solver);
    let mut figures = Vec::with_capacity(cycles as usize);
    let mut current: Option<FigureRecorder> = None;
    run_samples(
        &mut sim,
        cycle,
        input_interval_deg,
        0..per_cycle * cycles + 1,
        |k, s, adv, sim| {
            if let Some(rec) = current.as_mut() {
                rec.add(s, &adv.observation);
            }
            if k.is_multiple_of(per_cycle) {
                if let Some(rec) = current.take() {
                    figures.push(rec.finish(sim));
                }
                if k < per_cycle * cycles {
                    current = Some(FigureRecorder::start(sim, s, &adv.observation, 0.0));
                }
            }
        },
    )?;
    Ok(figures)
}

/// The reference time settings for `solver`: ESDIRK4 with a local error tolerance of
/// 1e-8 on every unknown, steps of at most 0.05 deg, Newton to 1e-11 with a fresh
/// Jacobian on every iteration; the cell count is `solver`'s (see [`Reference`] for the
/// spatial part).
///
/// Until 2026-12-18 the reference was BDF2 at 1e-7. On the second cycle at 40 cells that
/// reference was 2.98 % of the oil control ring's twist range from this one (at its
/// bounce after firing TDC), and BDF2 at 1e-8 2.24 % from it, while ESDIRK4 at 1e-9 is
/// 0.016 % from this one (BENCHMARKS.md, "Accuracy"). This one also takes a fifth of
/// BDF2's steps.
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

/// What the run is compared with.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// The reference's solver settings (normally [`reference_solver`]); its
    /// `cells_per_flank` is replaced by the run's times `cells_factor`.
    pub solver: SolverParams,
    /// Reference cells per flank as a multiple of the run's.
    pub cells_factor: usize,
    /// Whether to run the two refinements of the reference (its own error).
    pub convergence: bool,
}

impl Reference {
    /// Cells per flank of the refinement in space, as a multiple of the reference's.
    pub const SPACE_REFINEMENT: usize = 2;
    /// The refinement in time divides the reference's local error tolerance by this.
    pub const TIME_REFINEMENT: f64 = 10.0;

    /// The reference for a run at `run_cells` cells per flank.
    pub fn solver_for(&self, run_cells: usize) -> SolverParams {
        SolverParams {
            cells_per_flank: run_cells * self.cells_factor.max(1),
            ..self.solver.clone()
        }
    }

    /// The reference refined once more in time.
    pub fn refined_in_time(&self, run_cells: usize) -> SolverParams {
        let s = self.solver_for(run_cells);
        SolverParams {
            local_error_tolerance: s.local_error_tolerance / Self::TIME_REFINEMENT,
            ..s
        }
    }

    /// The reference refined once more in space.
    pub fn refined_in_space(&self, run_cells: usize) -> SolverParams {
        let s = self.solver_for(run_cells);
        SolverParams {
            cells_per_flank: s.cells_per_flank * Self::SPACE_REFINEMENT,
            ..s
        }
    }
}

/// The per-cycle outputs of a run, of its reference and of the reference's refinements.
#[derive(Debug, Clone, PartialEq)]
pub struct AccuracyReport {
    /// The run's solver settings.
    pub run_solver: SolverParams,
    /// The reference's solver settings (cells included).
    pub reference_solver: SolverParams,
    /// The run, cycle by cycle.
    pub run: Vec<CycleFigures>,
    /// The reference, cycle by cycle.
    pub reference: Vec<CycleFigures>,
    /// The reference refined in time and in space, if they were run.
    pub refinements: Option<[Vec<CycleFigures>; 2]>,
    /// Input interval of the runs, deg.
    pub input_interval_deg: f64,
}

/// Run `cycles` cycles of `params` with `solver` and with `reference` (and its two
/// refinements if asked for), all at inputs every `input_interval_deg`, in parallel
/// threads.
pub fn check(
    params: &RingPackParams,
    solver: &SolverParams,
    cycle: &EngineCycle,
    input_interval_deg: f64,
    cycles: u32,
    reference: &Reference,
) -> Result<AccuracyReport, (String, SimError)> {
    let cells = solver.cells_per_flank;
    let mut settings = vec![
        ("configured", solver.clone()),
        ("reference", reference.solver_for(cells)),
    ];
    if reference.convergence {
        settings.push((
            "reference refined in time",
            reference.refined_in_time(cells),
        ));
        settings.push((
            "reference refined in space",
            reference.refined_in_space(cells),
        ));
    }
    let results: Vec<Result<Vec<CycleFigures>, SimError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = settings
            .iter()
            .map(|(_, s)| {
                scope.spawn(move || record_cycles(params, s, cycle, input_interval_deg, cycles))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("an accuracy run panicked"))
            .collect()
    });
    let mut runs = Vec::new();
    for ((name, _), r) in settings.iter().zip(results) {
        runs.push(r.map_err(|e| (name.to_string(), e))?);
    }
    let mut runs = runs.into_iter();
    let run = runs.next().unwrap_or_default();
    let reference_figures = runs.next().unwrap_or_default();
    let refinements = match (runs.next(), runs.next()) {
        (Some(t), Some(s)) => Some([t, s]),
        _ => None,
    };
    Ok(AccuracyReport {
        run_solver: solver.clone(),
        reference_solver: settings[1].1.clone(),
        run,
        reference: reference_figures,
        refinements,
        input_interval_deg,
    })
}

impl AccuracyReport {
    /// Each cycle of the run against the reference.
    pub fn comparisons(&self) -> Vec<Comparison> {
        self.reference
            .iter()
            .zip(&self.run)
            .filter_map(|(r, x)| compare(r, x, &Limits::ENGINEERING).ok())
            .collect()
    }

    /// Each cycle of the reference against its refinement in time and in space, and the
    /// larger of the two errors (the reference's own error), if the refinements were run.
    pub fn reference_errors(&self) -> Option<Vec<[Comparison; 3]>> {
        let [t, s] = self.refinements.as_ref()?;
        Some(
            self.reference
                .iter()
                .zip(t)
                .zip(s)
                .filter_map(|((r, t), s)| {
                    let ct = compare(t, r, &Limits::ENGINEERING).ok()?;
                    let cs = compare(s, r, &Limits::ENGINEERING).ok()?;
                    let own = larger_errors(&ct, &cs);
                    Some([ct, cs, own])
                })
                .collect(),
        )
    }

    /// Whether the last cycle's every figure is within its limit of the reference.
    pub fn within(&self) -> bool {
        self.comparisons().last().is_some_and(Comparison::within)
    }

    /// The report as `ringpack bench --accuracy` prints it: one line per cycle for the
    /// run and for the reference's own error, then the last cycle in full.
    pub fn render(&self) -> String {
        let accs = self.comparisons();
        let own = self.reference_errors();
        let r = &self.reference_solver;
        let steps = |v: &[CycleFigures]| v.last().map_or(0, |c| c.steps);
        let mut s = format!(
            "reference: {:?}, local error {:e}, {} cells per flank (the run's {}), inputs every {} deg\n",
            r.time_scheme,
            r.local_error_tolerance,
            r.cells_per_flank,
            self.run_solver.cells_per_flank,
            self.input_interval_deg
        );
        if self.refinements.is_some() {
            s += &format!(
                "reference's own error: the larger of its differences from itself at local error {:e} and at {} cells\n",
                // printed as short as it is (1e-8 / 10 is 1e-9, not 1.0000000000000001e-9)
                format!("{:.6e}", r.local_error_tolerance / Reference::TIME_REFINEMENT)
                    .parse::<f64>()
                    .unwrap_or(f64::NAN),
                r.cells_per_flank * Reference::SPACE_REFINEMENT
            );
        }
        s += "largest error of each kind per cycle (* beyond its limit)\n";
        s += &format!("  {:<18}{}\n", "", Comparison::row_heading());
        for (i, a) in accs.iter().enumerate() {
            s += &format!("  {:<18}{}\n", format!("cycle {}", i + 1), a.row());
        }
        if let Some(own) = &own {
            for (i, [t, sp, _]) in own.iter().enumerate() {
                s += &format!("  {:<18}{}\n", format!("ref. {} time", i + 1), t.row());
                s += &format!("  {:<18}{}\n", format!("ref. {} space", i + 1), sp.row());
            }
        }
        if let Some(last) = accs.last() {
            s += &format!(
                "cycle {} against the reference ({} steps vs {}){}\n",
                accs.len(),
                steps(&self.run),
                steps(&self.reference),
                if last.within() {
                    ": every figure within its limit"
                } else {
                    ""
                }
            );
            let own_last = own.as_ref().and_then(|o| o.last()).map(|[_, _, c]| c);
            s += &last.render(own_last);
        }
        s
    }
}
