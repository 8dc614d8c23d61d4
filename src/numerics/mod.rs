//! Numerics: sparse LU, Newton's method with a line search, implicit time stepping.
//!
//! Nothing here knows about rings or grooves: the model is seen through
//! [`crate::numerics::problem::Problem`] (residual, Jacobian values, sparsity pattern).

pub mod params;
