//! Solver settings, as they appear in the configuration file (`solver:` section).

use serde::Deserialize;

/// Settings of the implicit solver. Angles are crank angles; they are turned into time
/// steps with the current engine speed.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverParams {
    /// Control volumes per flank clearance (thesis `N`), count.
    pub cells_per_flank: usize,
    /// Largest internal time step, crank-angle degrees.
    pub max_step_deg: f64,
    /// Smallest internal time step before the solver gives up with an error, deg.
    pub min_step_deg: f64,
    /// Convergence tolerance on the scaled residual (max norm), dimensionless.
    pub newton_tolerance: f64,
    /// Newton iterations per step before the step is cut, count.
    pub max_newton_iterations: usize,
}
