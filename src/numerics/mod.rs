#![allow(clippy::needless_range_loop)] // index loops mirror the equations in these numerical kernels
//! Numerics: sparse LU, Newton's method with a line search, implicit time stepping.
//!
//! Nothing here knows about rings or grooves: a model is seen through
//! [`newton::NonlinearSystem`] (residual, Jacobian entries, projection, scales) and
//! [`stepper::StepProblem`] (set up one implicit step).

pub mod bordered;
pub mod newton;
pub mod params;
pub mod sparse;
pub mod stepper;
