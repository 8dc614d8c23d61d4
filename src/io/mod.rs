//! Input and output: configuration files, traces, CSV and JSON outputs.

pub mod config;
