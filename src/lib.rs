//! # ringpack
//!
//! A coupled piston ring-pack model after Ke Jia (MIT, 2009): 2-D dynamics of every ring in
//! its groove, gas flow through ring gaps and flank channels, and a mass-conserving
//! two-phase (oil/gas) flow in every ring/groove clearance, solved together and implicitly
//! by Newton's method with an analytic Jacobian and a sparse LU.
//!
//! The modules are layers that point one way (see `ARCHITECTURE.md`):
//!
//! - [`physics`]: the elements of the model (rings, flank channels, gaps, regions), the
//!   engine-cycle inputs, and the state layout. No solver, no I/O.
//! - [`numerics`]: sparse LU, Newton with line search, implicit time stepping.
//! - [`io`]: configuration files, traces, CSV and JSON outputs.
//! - [`run`]: the simulation driver shared by the command line and the ROS node.
//! - [`cli`]: the `ringpack` command line.
//! - [`ros`]: the ROS 2 face: message types, `--ros-args`, loopback-only DDS contexts.

pub mod cli;
pub mod io;
pub mod numerics;
pub mod physics;
pub mod ros;
pub mod run;
