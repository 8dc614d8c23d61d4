//! The ring-pack step as the numerics layer sees it.

use crate::numerics::newton::NonlinearSystem;
use crate::numerics::stepper::StepProblem;
use crate::physics::assembly::Sink;
use crate::physics::flank::FlankProblem;
use crate::physics::system::{Boundary, EvalError, StepSystem};

impl NonlinearSystem for StepSystem<'_> {
    type Error = EvalError;

    fn len(&self) -> usize {
        self.pack.len()
    }

    fn eval<S: Sink>(&mut self, y: &[f64], r: &mut [f64], jac: &mut S) -> Result<(), EvalError> {
        StepSystem::eval(self, y, r, jac)
    }

    fn project(&self, y: &mut [f64]) {
        self.pack.project(y)
    }

    fn scales(&self, y: &[f64], unknown: &mut [f64], residual: &mut [f64]) {
        self.pack.scales_into(self.dt, y, unknown, residual)
    }

    fn band_blocks(&self) -> Vec<std::ops::Range<usize>> {
        self.pack.flank_blocks()
    }
}

impl StepProblem for StepSystem<'_> {
    type Input = Boundary;

    fn storage(&self, y: &[f64], s: &mut [f64]) {
        self.pack.storage_into(y, s)
    }

    fn begin_step(&mut self, history: &[f64], flux_weight: f64, input: &Boundary) {
        self.begin_step_with_history(history, flux_weight, *input)
    }

    fn error_scales(&mut self, y: &[f64], scales: &mut [f64]) {
        self.error_scales_into(y, scales)
    }
}

/// A single flank with prescribed boundaries and clearance (closed-form checks).
impl NonlinearSystem for FlankProblem {
    type Error = std::convert::Infallible;

    fn len(&self) -> usize {
        FlankProblem::len(self)
    }

    fn eval<S: Sink>(
        &mut self,
        y: &[f64],
        r: &mut [f64],
        jac: &mut S,
    ) -> Result<(), std::convert::Infallible> {
        FlankProblem::eval(self, y, r, jac);
        Ok(())
    }

    fn project(&self, y: &mut [f64]) {
        FlankProblem::project(self, y)
    }

    fn scales(&self, _y: &[f64], unknown: &mut [f64], residual: &mut [f64]) {
        self.scales_into(unknown, residual)
    }
}
