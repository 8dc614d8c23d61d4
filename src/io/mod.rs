//! I/O: configuration files, input traces, CSV and JSON outputs, rosbag2 (MCAP) recordings.

pub mod bag;
pub mod config;
pub mod output;
pub mod read_output;
pub mod trace;
