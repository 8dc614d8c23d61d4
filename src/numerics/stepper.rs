//! Implicit time stepping with an adaptive step inside each input interval.
//!
//! The stepper advances a [`StepProblem`] from `t0` to `t1` (one input interval), with
//! the inputs interpolated by the caller's `input_at(t)`. A step whose Newton solve fails
//! is halved and retried; a step that converges in few iterations lets the next one grow.
//! Failing at the minimum step is a typed error carrying the time, the step and the cause.

use super::newton::{Newton, NewtonError, NonlinearSystem};

/// A nonlinear system that is one implicit time step.
pub trait StepProblem: NonlinearSystem {
    /// The input values at the end of a step.
    type Input: Copy;
    /// Prepare the step from state `prev` over `dt` seconds ending at `input`.
    fn begin_step(&mut self, prev: &[f64], dt: f64, input: &Self::Input);
}

/// Step-size control.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepControl {
    /// Largest step, s.
    pub max_dt: f64,
    /// Smallest step, s; failing below it is an error.
    pub min_dt: f64,
    /// Growth factor after a fast convergence.
    pub grow: f64,
    /// A solve in at most this many iterations counts as fast.
    pub fast_iterations: usize,
}

/// The solver could not advance.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// Newton failed even at the minimum step.
    #[error("no convergence at the minimum step {dt:.3e} s at t = {t:.6e} s: {source}")]
    MinimumStep {
        /// Start of the failed step, s.
        t: f64,
        /// Its length, s.
        dt: f64,
        /// The last failure.
        source: NewtonError,
    },
    /// The interval is empty or reversed.
    #[error("interval [{t0}, {t1}] s is not increasing")]
    BadInterval {
        /// Start, s.
        t0: f64,
        /// End, s.
        t1: f64,
    },
}

/// Counters of accepted and rejected steps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepStats {
    /// Accepted steps.
    pub accepted: u64,
    /// Rejected (halved) steps.
    pub rejected: u64,
}

/// Adaptive implicit stepper.
#[derive(Debug)]
pub struct Stepper {
    /// The Newton solver and its workspace.
    pub newton: Newton,
    /// Step control.
    pub control: StepControl,
    /// Step to try next, s.
    pub dt_next: f64,
    /// Counters.
    pub stats: StepStats,
    /// Use a linear extrapolation of the last two states as Newton's first guess.
    pub extrapolate: bool,
    y_new: Vec<f64>,
    y_prev: Vec<f64>,
    dt_prev: f64,
}

impl Stepper {
    /// A stepper starting with the largest step.
    pub fn new(newton: Newton, control: StepControl) -> Self {
        Self {
            newton,
            control,
            dt_next: control.max_dt,
            stats: StepStats::default(),
            extrapolate: true,
            y_new: Vec::new(),
            y_prev: Vec::new(),
            dt_prev: 0.0,
        }
    }

    /// Advance `y` from `t0` to `t1`. `on_step(sys, t_end, dt, y)` runs after every
    /// accepted step with the system still set up for that step.
    pub fn advance<P: StepProblem>(
        &mut self,
        sys: &mut P,
        y: &mut [f64],
        t0: f64,
        t1: f64,
        input_at: impl Fn(f64) -> P::Input,
        mut on_step: impl FnMut(&mut P, f64, f64, &[f64]),
    ) -> Result<(), StepError> {
        if t1.partial_cmp(&t0) != Some(std::cmp::Ordering::Greater) {
            return Err(StepError::BadInterval { t0, t1 });
        }
        let c = self.control;
        let mut t = t0;
        while t < t1 {
            let remaining = t1 - t;
            let mut dt = self.dt_next.min(c.max_dt).max(c.min_dt);
            // land on t1 without leaving a sliver behind
            if dt >= remaining * 0.999 || remaining - dt < 0.05 * dt {
                dt = remaining.min(dt.max(remaining));
            }
            let dt_planned = self.dt_next;
            loop {
                let t_end = if dt >= remaining { t1 } else { t + dt };
                let dt_actual = t_end - t;
                sys.begin_step(y, dt_actual, &input_at(t_end));
                self.y_new.clear();
                self.y_new.extend_from_slice(y);
                if self.extrapolate && self.dt_prev > 0.0 && self.y_prev.len() == y.len() {
                    // first guess on the line through the last two states
                    let w = (dt_actual / self.dt_prev).min(2.0);
                    for ((n, &c), &p) in self.y_new.iter_mut().zip(y.iter()).zip(&self.y_prev) {
                        *n = c + w * (c - p);
                    }
                }
                match self.newton.solve(sys, &mut self.y_new) {
                    Ok(iterations) => {
                        self.stats.accepted += 1;
                        self.y_prev.clear();
                        self.y_prev.extend_from_slice(y);
                        self.dt_prev = dt_actual;
                        y.copy_from_slice(&self.y_new);
                        on_step(sys, t_end, dt_actual, y);
                        t = t_end;
                        self.dt_next = if iterations <= c.fast_iterations {
                            (dt_planned.max(dt_actual) * c.grow).min(c.max_dt)
                        } else if dt_actual < dt_planned {
                            dt_actual
                        } else {
                            dt_planned
                        };
                        break;
                    }
                    Err(e) => {
                        self.stats.rejected += 1;
                        // a failed step is no basis for extrapolation
                        self.dt_prev = 0.0;
                        if dt_actual <= c.min_dt * 1.000001 {
                            return Err(StepError::MinimumStep {
                                t,
                                dt: dt_actual,
                                source: e,
                            });
                        }
                        dt = (0.5 * dt_actual).max(c.min_dt);
                        self.dt_next = dt;
                    }
                }
            }
        }
        Ok(())
    }
}
