//! The node's log: every record goes to stderr (`ringpack-node: ...`) and to `/rosout` as an
//! `rcl_interfaces/Log` (level, logger name, message, source file, function and line), as
//! rcl's logging does, so that `rqt_console` and `ros2 topic echo /rosout` show the node.

use ros2_client::builtin_interfaces::Time;
use ros2_client::log::LogLevel;
use ros2_client::rosout::{NodeLoggingHandle, RosoutRaw};

use crate::ros::msgs::diagnostic_msgs::DiagnosticStatus;

/// rcl's logger name of a node: its fully qualified name without the leading `/`, with `.`
/// for `/` (`/cyl3/ringpack` logs as `cyl3.ringpack`).
pub fn logger_name(fully_qualified: &str) -> String {
    fully_qualified.trim_start_matches('/').replace('/', ".")
}

/// The `/rosout` level of a diagnostic level (OK is INFO, WARN is WARN, ERROR and STALE are
/// ERROR).
pub fn level_of_diagnostic(level: u8) -> LogLevel {
    match level {
        DiagnosticStatus::OK => LogLevel::Info,
        DiagnosticStatus::WARN => LogLevel::Warn,
        _ => LogLevel::Error,
    }
}

/// Where the node logs.
pub struct NodeLog {
    handle: NodeLoggingHandle,
    name: String,
}

impl NodeLog {
    /// Logs through `handle` (its node must have rosout enabled) as the logger of the node
    /// `fully_qualified`.
    pub fn new(handle: NodeLoggingHandle, fully_qualified: &str) -> Self {
        Self {
            handle,
            name: logger_name(fully_qualified),
        }
    }

    /// One record: on stderr, and on `/rosout` stamped now, with its source location.
    pub fn log(&self, level: LogLevel, msg: &str, file: &str, function: &str, line: u32) {
        eprintln!("ringpack-node: {msg}");
        self.rosout(level, msg, file, function, line);
    }

    /// One record on `/rosout` only (for text already printed on stderr).
    pub fn rosout(&self, level: LogLevel, msg: &str, file: &str, function: &str, line: u32) {
        let stamp = Time::now();
        self.handle
            .rosout_raw(stamp, level, &self.name, msg, file, function, line);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logger_names_are_rcl_s() {
        assert_eq!(logger_name("/ringpack"), "ringpack");
        assert_eq!(logger_name("/cyl3/ringpack"), "cyl3.ringpack");
        assert!(matches!(
            level_of_diagnostic(DiagnosticStatus::WARN),
            LogLevel::Warn
        ));
        assert!(matches!(
            level_of_diagnostic(DiagnosticStatus::ERROR),
            LogLevel::Error
        ));
    }
}
