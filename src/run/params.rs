//! Run settings, as they appear in the configuration file (`output:` section).

use serde::Deserialize;

/// What an offline run samples and writes.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputParams {
    /// Crank-angle interval of the input samples fed to the model (the node gets these
    /// from its topics; `simulate` samples the engine cycle at this interval), deg.
    pub input_interval_deg: f64,
    /// Crank-angle interval of the time-series CSV rows, deg (a multiple of the input
    /// interval).
    pub output_interval_deg: f64,
    /// Crank angles within the cycle (0..720) at which flank profiles are written, deg.
    pub profile_crank_angles_deg: Vec<f64>,
}
