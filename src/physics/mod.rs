//! Physics: the elements of the ring-pack model and their residuals. No solver, no I/O.

pub mod params;
