//! I/O: configuration files, input traces, CSV and JSON outputs.

pub mod config;
pub mod output;
pub mod read_output;
pub mod trace;
