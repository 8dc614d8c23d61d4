#![allow(clippy::needless_range_loop)] // index loops mirror the equations in these numerical kernels
//! Physics: the elements of the ring-pack model and their residuals. No solver, no I/O.
//!
//! - [`params`]: the physical parameters as configured.
//! - [`geometry`]: flank grids, clearance profiles, volumes, ring properties.
//! - [`layout`]: the named state layout (where every unknown lives).
//! - [`props`]: gas and oil properties, the ring-gap orifice.
//! - [`flank`]: the two-phase flank channel and its boundary reservoirs.
//! - [`ring`]: forces and moments on a ring.
//! - [`system`]: the coupled system of one implicit step, and the outputs of a state.
//! - [`assembly`]: where elements write Jacobian entries.
//! - [`engine`]: the engine-cycle inputs (slider crank, synthetic pressure, traces).
//! - [`fixtures`]: small built-in packs for tests and benchmarks.

pub mod assembly;
pub mod engine;
pub mod fixtures;
pub mod flank;
pub mod geometry;
pub mod layout;
pub mod params;
pub mod props;
pub mod ring;
pub mod system;
