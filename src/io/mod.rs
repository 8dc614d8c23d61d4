//! Configuration files, input traces, CSV and JSON outputs.

pub mod trace;
