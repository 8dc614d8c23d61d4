//! Engine-cycle inputs: cylinder pressure and piston kinematics as functions of time.
//!
//! # Conventions
//!
//! - Crank angle, rad: 0 = TDC at the start of intake, firing TDC at 2 pi (360 deg), one
//!   four-stroke cycle is 4 pi (720 deg). Every input is periodic over 4 pi. With a
//!   piston-pin offset, 0 is the geometric TDC (position minimal), see [`kinematics`].
//! - Piston position: m from TDC, positive towards the crankshaft. Velocity and
//!   acceleration: positive towards the cylinder head (at TDC the acceleration is
//!   negative, about `-r omega^2 (1 + r / l)`).
//!
//! # Pieces
//!
//! - [`SliderCrank`]: exact offset slider-crank kinematics ([`kinematics`]).
//! - [`SyntheticPressureCycle`]: a firing (Wiebe heat release) or motored pressure cycle
//!   with blended, continuous gas exchange, tabulated and cheap to evaluate ([`pressure`]).
//! - [`CylinderCycle`]: a 0-D single-zone cylinder model (Wiebe heat release, Woschni wall
//!   heat, valve flow to manifolds) integrated to its periodic cycle and tabulated
//!   ([`cylinder`]).
//! - [`PressureTrace`], [`KinematicsTrace`]: tabulated inputs ([`trace`]); the CSV reader
//!   and the config-to-[`EngineCycle`] builder are in `crate::io::trace`.
//! - [`EngineCycle`]: one pressure source and one kinematics source at a constant speed,
//!   sampled by time or crank angle.
//!
//! # Config
//!
//! The config blocks `engine` ([`EngineConfig`]), `cylinder_pressure`
//! ([`CylinderPressureConfig`]) and `piston_kinematics` ([`PistonKinematicsConfig`]),
//! grouped in [`EngineCycleConfig`]. Every key is required (`deny_unknown_fields`, no
//! serde defaults); `check` methods push a [`FieldError`] with the key path for every
//! out-of-range value.

pub mod cylinder;
pub mod kinematics;
pub mod pressure;
pub mod trace;

use std::f64::consts::PI;
use std::fmt;

use serde::{Deserialize, Serialize};

pub use cylinder::{CylinderCycle, CylinderModelParams, CylinderReport};
pub use kinematics::{PistonState, SliderCrank};
pub use pressure::{PressureMode, SyntheticPressure, SyntheticPressureCycle};
pub use trace::{KinematicsTrace, PressureTrace};

/// One out-of-range config value, with its key path.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Key path of the offending value, e.g. `"engine.bore_m"`.
    pub path: String,
    /// What is wrong, with the allowed range and the value found, e.g.
    /// `"must be in (0.01, 1] m, got -0.1"`.
    pub message: String,
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.message)
    }
}

/// Errors building engine-cycle inputs. Trace variants carry 0-based row indices; the CSV
/// reader in `crate::io::trace` reports file, line and column instead.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// The slider crank cannot be assembled or is degenerate.
    #[error(
        "invalid slider-crank geometry: bore {bore_m} m, stroke {stroke_m} m, rod length \
         {rod_length_m} m, pin offset {pin_offset_m} m (need positive bore and stroke and \
         rod length > stroke / 2 + |pin offset|)"
    )]
    InvalidGeometry {
        /// Bore, m.
        bore_m: f64,
        /// Stroke, m.
        stroke_m: f64,
        /// Rod length, m.
        rod_length_m: f64,
        /// Pin offset, m.
        pin_offset_m: f64,
    },
    /// A synthetic-pressure parameter is out of its physical range.
    #[error("invalid synthetic pressure parameter {name} = {value}")]
    InvalidPressureParameter {
        /// Field name.
        name: &'static str,
        /// Value found.
        value: f64,
    },
    /// A config value failed its range check.
    #[error("invalid config value: {0}")]
    InvalidConfig(FieldError),
    /// The firing target peak is not above the motored (no heat release) peak.
    #[error(
        "firing peak pressure {peak_pressure_pa} Pa must exceed the motored peak \
         {motored_peak_pa} Pa of this intake pressure, compression ratio and exponent"
    )]
    PeakBelowMotored {
        /// Target peak, Pa.
        peak_pressure_pa: f64,
        /// Peak without heat release, Pa.
        motored_peak_pa: f64,
    },
    /// The heat-release search could not reach the target peak.
    #[error(
        "heat release search did not reach the peak {peak_pressure_pa} Pa (reached \
         {reached_pa} Pa with {heat_release_j} J)"
    )]
    HeatReleaseNotBracketed {
        /// Target peak, Pa.
        peak_pressure_pa: f64,
        /// Highest peak reached, Pa.
        reached_pa: f64,
        /// Heat release tried last, J.
        heat_release_j: f64,
    },
    /// A trace needs at least 2 rows.
    #[error("a trace needs at least 2 rows, got {rows}")]
    TraceTooShort {
        /// Rows found.
        rows: usize,
    },
    /// A trace value is NaN or infinite.
    #[error("trace row {index}, column {column}: value {value} is not finite")]
    TraceNonFinite {
        /// 0-based row index.
        index: usize,
        /// Column name.
        column: &'static str,
        /// Value found.
        value: f64,
    },
    /// Trace crank angles must increase strictly.
    #[error(
        "trace row {index}: crank angle {angle_deg} deg does not exceed the previous \
         {previous_deg} deg"
    )]
    TraceAngleNotIncreasing {
        /// 0-based row index of the offending row.
        index: usize,
        /// Angle of the row before, deg.
        previous_deg: f64,
        /// Angle of this row, deg.
        angle_deg: f64,
    },
    /// Trace crank angles span more than one cycle.
    #[error("trace spans {span_deg} deg, more than one 720-deg cycle")]
    TraceSpanTooLarge {
        /// Last minus first angle, deg.
        span_deg: f64,
    },
    /// Trace pressures must be positive.
    #[error("trace row {index}: pressure {pressure_pa} Pa is not positive")]
    TraceNonPositivePressure {
        /// 0-based row index.
        index: usize,
        /// Value found, Pa.
        pressure_pa: f64,
    },
    /// Trace columns differ in length.
    #[error("trace columns differ in length: {angles} angles, {values} values")]
    TraceLengthMismatch {
        /// Number of angles.
        angles: usize,
        /// Number of values in the other column.
        values: usize,
    },
    /// The engine speed must be positive and finite.
    #[error("engine speed must be positive and finite, got {speed_rpm} rpm")]
    InvalidSpeed {
        /// Speed found, rpm.
        speed_rpm: f64,
    },
    /// The cylinder model's fuel needs more air than is trapped.
    #[error(
        "fuel {fuel_kg} kg per cycle exceeds the stoichiometric fuel {stoichiometric_fuel_kg} \
         kg of the fresh air trapped at intake-valve closing (equivalence ratio above 1)"
    )]
    FuelAboveStoichiometric {
        /// Fuel per cycle, kg.
        fuel_kg: f64,
        /// Stoichiometric fuel of the trapped air, kg.
        stoichiometric_fuel_kg: f64,
    },
    /// The cylinder model's integration left the physical range.
    #[error(
        "cylinder model diverged at {crank_angle_deg} deg (pressure {pressure_pa} Pa, \
         temperature {temperature_k} K)"
    )]
    CylinderModelDiverged {
        /// Crank angle, deg in [0, 720).
        crank_angle_deg: f64,
        /// Pressure there, Pa.
        pressure_pa: f64,
        /// Temperature there, K.
        temperature_k: f64,
    },
    /// The cylinder model did not reach a periodic cycle.
    #[error("cylinder model not periodic after {cycles} cycles (last relative change {change})")]
    CylinderModelNotPeriodic {
        /// Cycles integrated.
        cycles: usize,
        /// Largest relative change of the state over the last cycle.
        change: f64,
    },
    /// The start crank angle must be finite.
    #[error("start crank angle must be finite, got {crank_angle_rad} rad")]
    InvalidStartAngle {
        /// Angle found, rad.
        crank_angle_rad: f64,
    },
}

/// `"{path}.{field}"`, or `field` when `path` is empty.
pub(crate) fn join(path: &str, field: &str) -> String {
    if path.is_empty() {
        field.to_string()
    } else {
        format!("{path}.{field}")
    }
}

fn with_unit(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// Pushes an error unless `lo < value <= hi` (NaN fails).
pub(crate) fn check_range_open_closed(
    errs: &mut Vec<FieldError>,
    path: &str,
    value: f64,
    lo: f64,
    hi: f64,
    unit: &str,
) {
    if !(value > lo && value <= hi) {
        errs.push(FieldError {
            path: path.to_string(),
            message: format!("must be in ({lo}, {hi}]{}, got {value}", with_unit(unit)),
        });
    }
}

/// Pushes an error unless `lo <= value <= hi` (NaN fails).
pub(crate) fn check_range_closed(
    errs: &mut Vec<FieldError>,
    path: &str,
    value: f64,
    lo: f64,
    hi: f64,
    unit: &str,
) {
    if !(value >= lo && value <= hi) {
        errs.push(FieldError {
            path: path.to_string(),
            message: format!("must be in [{lo}, {hi}]{}, got {value}", with_unit(unit)),
        });
    }
}

/// Config block `engine`: slider-crank geometry and the constant engine speed.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EngineConfig {
    /// Cylinder bore diameter, m, in (0.01, 1].
    pub bore_m: f64,
    /// Stroke (twice the crank radius), m, in (0.01, 2].
    pub stroke_m: f64,
    /// Connecting-rod length, m, in (stroke / 2 + |pin offset|, 10].
    pub rod_length_m: f64,
    /// Piston-pin offset, m, |offset| < bore / 2; sign as in [`SliderCrank::pin_offset_m`].
    pub pin_offset_m: f64,
    /// Constant engine (crankshaft) speed, rev/min, in (0, 30000].
    pub speed_rpm: f64,
}

impl EngineConfig {
    /// The slider-crank geometry of this block.
    pub fn slider_crank(&self) -> SliderCrank {
        SliderCrank {
            bore_m: self.bore_m,
            stroke_m: self.stroke_m,
            rod_length_m: self.rod_length_m,
            pin_offset_m: self.pin_offset_m,
        }
    }

    /// Crank angular speed `2 pi speed_rpm / 60`, rad/s.
    pub fn omega_rad_per_s(&self) -> f64 {
        rpm_to_rad_per_s(self.speed_rpm)
    }

    /// Pushes a [`FieldError`] for every out-of-range field (ranges on the fields), paths
    /// `"{path}.<field>"`.
    pub fn check(&self, path: &str, errs: &mut Vec<FieldError>) {
        kinematics::check_geometry(
            path,
            self.bore_m,
            self.stroke_m,
            self.rod_length_m,
            self.pin_offset_m,
            errs,
        );
        check_range_open_closed(
            errs,
            &join(path, "speed_rpm"),
            self.speed_rpm,
            0.0,
            30000.0,
            "rpm",
        );
    }
}

/// Where the cylinder pressure comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureSourceKind {
    /// [`SyntheticPressureCycle`] from the `synthetic` block.
    Synthetic,
    /// CSV file `csv_path` with columns `crank_angle_deg,pressure_pa`.
    Csv,
    /// [`CylinderCycle`]: the 0-D cylinder model of the `model` block.
    Model,
}

/// Config block `cylinder_pressure`.
///
/// `csv_path`, `synthetic` and `model` are all required whatever the `source`, so the
/// config is uniform; the unused ones are ignored and not range-checked (an unused
/// `csv_path` may be `""`). A synthetic cycle and the model take their volume from the
/// `engine` slider-crank geometry, even when the kinematics come from a CSV trace.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderPressureConfig {
    /// Synthetic cycle or CSV trace.
    pub source: PressureSourceKind,
    /// CSV trace path (columns `crank_angle_deg,pressure_pa`); relative paths are
    /// resolved against the base directory given to the builder (normally the config
    /// file's directory).
    pub csv_path: String,
    /// Synthetic cycle parameters.
    pub synthetic: SyntheticPressure,
    /// 0-D cylinder model parameters.
    pub model: CylinderModelParams,
}

impl CylinderPressureConfig {
    /// Pushes a [`FieldError`] for a missing `csv_path` (source `csv`) or for every
    /// out-of-range `synthetic` field (source `synthetic`) or `model` field (source
    /// `model`).
    pub fn check(&self, path: &str, errs: &mut Vec<FieldError>) {
        match self.source {
            PressureSourceKind::Csv => check_csv_path(path, &self.csv_path, errs),
            PressureSourceKind::Synthetic => self.synthetic.check(&join(path, "synthetic"), errs),
            PressureSourceKind::Model => self.model.check(&join(path, "model"), errs),
        }
    }
}

/// Where the piston kinematics come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum KinematicsSourceKind {
    /// [`SliderCrank`] from the `engine` block at `speed_rpm`.
    SliderCrank,
    /// CSV file `csv_path` with columns
    /// `crank_angle_deg,position_m,velocity_m_per_s,acceleration_m_per_s2`.
    Csv,
}

/// Config block `piston_kinematics`. `csv_path` is required whatever the `source` (may be
/// `""` when unused).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PistonKinematicsConfig {
    /// Slider crank or CSV trace.
    pub source: KinematicsSourceKind,
    /// CSV trace path; relative paths are resolved against the builder's base directory.
    /// The trace's velocity and acceleration must belong to `engine.speed_rpm`.
    pub csv_path: String,
}

impl PistonKinematicsConfig {
    /// Pushes a [`FieldError`] for a missing `csv_path` when the source is `csv`.
    pub fn check(&self, path: &str, errs: &mut Vec<FieldError>) {
        if self.source == KinematicsSourceKind::Csv {
            check_csv_path(path, &self.csv_path, errs);
        }
    }
}

fn check_csv_path(path: &str, csv_path: &str, errs: &mut Vec<FieldError>) {
    if csv_path.trim().is_empty() {
        errs.push(FieldError {
            path: join(path, "csv_path"),
            message: "must name a CSV file when source is csv, got \"\"".to_string(),
        });
    }
}

/// The three engine-cycle config blocks together.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EngineCycleConfig {
    /// Block `engine`.
    pub engine: EngineConfig,
    /// Block `cylinder_pressure`.
    pub cylinder_pressure: CylinderPressureConfig,
    /// Block `piston_kinematics`.
    pub piston_kinematics: PistonKinematicsConfig,
}

impl EngineCycleConfig {
    /// Checks all three blocks (paths `"{path}.engine.bore_m"` etc., or `"engine.bore_m"`
    /// for an empty `path`), plus the cross-block condition that a firing peak exceeds the
    /// motored peak of the geometry (reported at
    /// `cylinder_pressure.synthetic.peak_pressure_pa`).
    pub fn check(&self, path: &str, errs: &mut Vec<FieldError>) {
        let n_before = errs.len();
        self.engine.check(&join(path, "engine"), errs);
        let cp = join(path, "cylinder_pressure");
        self.cylinder_pressure.check(&cp, errs);
        self.piston_kinematics
            .check(&join(path, "piston_kinematics"), errs);
        let syn = &self.cylinder_pressure.synthetic;
        if errs.len() == n_before
            && self.cylinder_pressure.source == PressureSourceKind::Synthetic
            && syn.mode == PressureMode::Firing
        {
            if let Some(motored) = syn.motored_peak_pa(&self.engine.slider_crank()) {
                if syn.peak_pressure_pa <= motored {
                    errs.push(FieldError {
                        path: join(&join(&cp, "synthetic"), "peak_pressure_pa"),
                        message: format!(
                            "must exceed the motored peak {motored} Pa (intake pressure, \
                             compression ratio, polytropic exponent), got {}",
                            syn.peak_pressure_pa
                        ),
                    });
                }
            }
        }
    }
}

/// Crank speed in rad/s for a speed in rev/min.
pub fn rpm_to_rad_per_s(speed_rpm: f64) -> f64 {
    speed_rpm * 2.0 * PI / 60.0
}

/// A cylinder-pressure source.
#[derive(Debug, Clone, PartialEq)]
pub enum PressureSource {
    /// Synthetic firing or motored cycle.
    Synthetic(SyntheticPressureCycle),
    /// Tabulated trace.
    Trace(PressureTrace),
    /// Periodic cycle of the 0-D cylinder model.
    Model(Box<CylinderCycle>),
}

impl PressureSource {
    /// Builds a synthetic source for `params` on the volume of `geometry`.
    pub fn synthetic(
        params: &SyntheticPressure,
        geometry: &SliderCrank,
    ) -> Result<Self, EngineError> {
        SyntheticPressureCycle::new(params, geometry).map(Self::Synthetic)
    }

    /// Builds the 0-D cylinder model's periodic cycle for `params` on `geometry` at
    /// `speed_rpm`.
    pub fn model(
        params: &CylinderModelParams,
        geometry: &SliderCrank,
        speed_rpm: f64,
    ) -> Result<Self, EngineError> {
        CylinderCycle::new(params, geometry, speed_rpm).map(|c| Self::Model(Box::new(c)))
    }

    /// The source of `cfg` when it needs no file (source `synthetic` or `model`);
    /// `Ok(None)` for `csv`.
    pub fn from_config_without_files(cfg: &EngineCycleConfig) -> Result<Option<Self>, EngineError> {
        let geometry = cfg.engine.slider_crank();
        let cp = &cfg.cylinder_pressure;
        match cp.source {
            PressureSourceKind::Synthetic => Self::synthetic(&cp.synthetic, &geometry).map(Some),
            PressureSourceKind::Model => {
                Self::model(&cp.model, &geometry, cfg.engine.speed_rpm).map(Some)
            }
            PressureSourceKind::Csv => Ok(None),
        }
    }

    /// Peak, IMEP, pressure fall rate (and, for the model, pressure at exhaust-valve
    /// opening) of this source over one cycle, with the volume of `geometry` (see
    /// [`PressureCycleStats`]).
    pub fn cycle_stats(&self, geometry: &SliderCrank) -> PressureCycleStats {
        let evo = match self {
            Self::Model(c) => Some(c.params().exhaust.opening_deg),
            _ => None,
        };
        PressureCycleStats::of(|rad| self.pressure_pa(rad), geometry, evo)
    }

    /// Cylinder pressure, Pa, at `crank_angle_rad` (periodic in 4 pi).
    pub fn pressure_pa(&self, crank_angle_rad: f64) -> f64 {
        match self {
            Self::Synthetic(s) => s.pressure_pa(crank_angle_rad),
            Self::Trace(t) => t.pressure_pa(crank_angle_rad),
            Self::Model(c) => c.pressure_pa(crank_angle_rad),
        }
    }
}

/// One cycle of a cylinder-pressure source seen as an engine engineer reads it (the
/// `cylinder_pressure` entry of `summary.json`). Sampled every [`STATS_STEP_DEG`];
/// volumes from the slider crank (displacement `A travel`, `dV` exact), so IMEP needs no
/// clearance volume.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PressureCycleStats {
    /// Peak cylinder pressure, Pa.
    pub peak_pressure_pa: f64,
    /// Crank angle of the peak, deg in [0, 720) (firing TDC = 360).
    pub peak_crank_angle_deg: f64,
    /// Net IMEP `oint p dV / V_d` over the 720-deg cycle, Pa.
    pub imep_net_pa: f64,
    /// Gross IMEP `int p dV / V_d` over compression and expansion (180 to 540 deg), Pa.
    pub imep_gross_pa: f64,
    /// Steepest pressure fall `-dp/dtheta` from firing TDC to 720 deg (the blowdown when
    /// the exhaust valve opens), Pa/deg.
    pub max_pressure_fall_pa_per_deg: f64,
    /// Crank angle of that steepest fall, deg.
    pub max_pressure_fall_crank_angle_deg: f64,
    /// Exhaust-valve opening (at its timing lift), deg (the model source only).
    pub exhaust_valve_opening_deg: Option<f64>,
    /// Pressure at exhaust-valve opening, Pa (the model source only).
    pub pressure_at_exhaust_valve_opening_pa: Option<f64>,
    /// Blowdown rate: the steepest `-dp/dtheta` within [`BLOWDOWN_WINDOW_DEG`] after
    /// exhaust-valve opening, Pa/deg (the model source only).
    pub max_blowdown_rate_pa_per_deg: Option<f64>,
}

/// Window after exhaust-valve opening searched for the blowdown rate, deg.
pub const BLOWDOWN_WINDOW_DEG: f64 = 90.0;

/// Sampling interval of [`PressureCycleStats`], deg.
pub const STATS_STEP_DEG: f64 = 0.01;

impl PressureCycleStats {
    /// The statistics of the pressure `p(crank_angle_rad)` on `geometry`, with the
    /// exhaust-valve opening `evo_deg` if known.
    pub fn of(p: impl Fn(f64) -> f64, geometry: &SliderCrank, evo_deg: Option<f64>) -> Self {
        let n = (720.0 / STATS_STEP_DEG).round() as usize;
        let area = geometry.piston_area_m2();
        let vd = area * geometry.piston_travel_m();
        let at = |k: usize| {
            let deg = k as f64 * STATS_STEP_DEG;
            let rad = deg.to_radians();
            (deg, p(rad), area * geometry.piston(rad, 1.0).position_m)
        };
        let (mut peak, mut peak_deg) = (f64::MIN, 0.0);
        let (mut fall, mut fall_deg) = (f64::MIN, 0.0);
        let (mut w_net, mut w_gross) = (0.0, 0.0);
        let mut blowdown = f64::MIN;
        let mut prev = at(0);
        for k in 1..=n {
            let cur = at(k);
            if prev.1 > peak {
                (peak, peak_deg) = (prev.1, prev.0);
            }
            let dw = 0.5 * (prev.1 + cur.1) * (cur.2 - prev.2);
            w_net += dw;
            let mid = 0.5 * (prev.0 + cur.0);
            if (180.0..540.0).contains(&mid) {
                w_gross += dw;
            }
            let rate = (prev.1 - cur.1) / STATS_STEP_DEG;
            if mid >= 360.0 && rate > fall {
                (fall, fall_deg) = (rate, mid);
            }
            if let Some(evo) = evo_deg {
                let after = (mid - evo).rem_euclid(720.0);
                if after <= BLOWDOWN_WINDOW_DEG {
                    blowdown = blowdown.max(rate);
                }
            }
            prev = cur;
        }
        Self {
            peak_pressure_pa: peak,
            peak_crank_angle_deg: peak_deg,
            imep_net_pa: w_net / vd,
            imep_gross_pa: w_gross / vd,
            max_pressure_fall_pa_per_deg: fall,
            max_pressure_fall_crank_angle_deg: fall_deg,
            exhaust_valve_opening_deg: evo_deg,
            pressure_at_exhaust_valve_opening_pa: evo_deg.map(|d| p(d.to_radians())),
            max_blowdown_rate_pa_per_deg: evo_deg.map(|_| blowdown),
        }
    }
}

/// A piston-kinematics source.
#[derive(Debug, Clone, PartialEq)]
pub enum KinematicsSource {
    /// Exact slider crank at the cycle's constant speed.
    SliderCrank(SliderCrank),
    /// Tabulated trace (used as given, whatever the speed).
    Trace(KinematicsTrace),
}

/// One sample of the engine-cycle inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleSample {
    /// Time, s, since the start of the run.
    pub time_s: f64,
    /// Crank angle, rad, unwrapped: `omega * time_s + start_crank_angle_rad` (not reduced
    /// modulo 4 pi).
    pub crank_angle_rad: f64,
    /// Cylinder (gas) pressure above the top ring, Pa.
    pub cylinder_pressure_pa: f64,
    /// Piston position, velocity and acceleration.
    pub piston: PistonState,
    /// Crank angular speed, rad/s.
    pub engine_speed_rad_per_s: f64,
}

/// Cylinder pressure and piston kinematics at a constant engine speed.
#[derive(Debug, Clone, PartialEq)]
pub struct EngineCycle {
    pressure: PressureSource,
    kinematics: KinematicsSource,
    speed_rpm: f64,
    omega_rad_per_s: f64,
    start_crank_angle_rad: f64,
}

impl EngineCycle {
    /// Combines the sources at `speed_rpm` (> 0, finite), starting at crank angle 0 at
    /// time 0. A slider-crank source is validated.
    pub fn new(
        pressure: PressureSource,
        kinematics: KinematicsSource,
        speed_rpm: f64,
    ) -> Result<Self, EngineError> {
        if !(speed_rpm > 0.0 && speed_rpm.is_finite()) {
            return Err(EngineError::InvalidSpeed { speed_rpm });
        }
        if let KinematicsSource::SliderCrank(g) = &kinematics {
            g.validate()?;
        }
        Ok(Self {
            pressure,
            kinematics,
            speed_rpm,
            omega_rad_per_s: rpm_to_rad_per_s(speed_rpm),
            start_crank_angle_rad: 0.0,
        })
    }

    /// Builds a synthetic-pressure or model, slider-crank cycle from a config that needs no
    /// file (both sources not `csv`); otherwise use `crate::io::trace::load_engine_cycle`.
    /// Returns `Ok(None)` when a source is `csv`.
    pub fn from_config_without_files(cfg: &EngineCycleConfig) -> Result<Option<Self>, EngineError> {
        if cfg.piston_kinematics.source != KinematicsSourceKind::SliderCrank {
            return Ok(None);
        }
        let Some(pressure) = PressureSource::from_config_without_files(cfg)? else {
            return Ok(None);
        };
        let geometry = cfg.engine.slider_crank();
        Self::new(
            pressure,
            KinematicsSource::SliderCrank(geometry),
            cfg.engine.speed_rpm,
        )
        .map(Some)
    }

    /// The same cycle with crank angle `start_crank_angle_rad` (finite) at time 0.
    pub fn with_start_crank_angle_rad(
        mut self,
        start_crank_angle_rad: f64,
    ) -> Result<Self, EngineError> {
        if !start_crank_angle_rad.is_finite() {
            return Err(EngineError::InvalidStartAngle {
                crank_angle_rad: start_crank_angle_rad,
            });
        }
        self.start_crank_angle_rad = start_crank_angle_rad;
        Ok(self)
    }

    /// Engine speed, rev/min.
    pub fn speed_rpm(&self) -> f64 {
        self.speed_rpm
    }

    /// Crank angular speed, rad/s.
    pub fn omega_rad_per_s(&self) -> f64 {
        self.omega_rad_per_s
    }

    /// Crank angle at time 0, rad.
    pub fn start_crank_angle_rad(&self) -> f64 {
        self.start_crank_angle_rad
    }

    /// Duration of one 720-deg cycle, s.
    pub fn cycle_duration_s(&self) -> f64 {
        4.0 * PI / self.omega_rad_per_s
    }

    /// The pressure source.
    pub fn pressure_source(&self) -> &PressureSource {
        &self.pressure
    }

    /// The kinematics source.
    pub fn kinematics_source(&self) -> &KinematicsSource {
        &self.kinematics
    }

    /// Inputs at `time_s` (crank angle `omega * time_s + start`).
    pub fn sample(&self, time_s: f64) -> CycleSample {
        let crank_angle_rad = self.omega_rad_per_s * time_s + self.start_crank_angle_rad;
        self.sample_with(time_s, crank_angle_rad)
    }

    /// Inputs at the (unwrapped) crank angle `crank_angle_rad`; `time_s` in the sample is
    /// `(crank_angle_rad - start) / omega`.
    pub fn sample_at_angle(&self, crank_angle_rad: f64) -> CycleSample {
        let time_s = (crank_angle_rad - self.start_crank_angle_rad) / self.omega_rad_per_s;
        self.sample_with(time_s, crank_angle_rad)
    }

    fn sample_with(&self, time_s: f64, crank_angle_rad: f64) -> CycleSample {
        let piston = match &self.kinematics {
            KinematicsSource::SliderCrank(g) => g.piston(crank_angle_rad, self.omega_rad_per_s),
            KinematicsSource::Trace(t) => t.piston(crank_angle_rad),
        };
        CycleSample {
            time_s,
            crank_angle_rad,
            cylinder_pressure_pa: self.pressure.pressure_pa(crank_angle_rad),
            piston,
            engine_speed_rad_per_s: self.omega_rad_per_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) const EXAMPLE_YAML: &str = "
engine:
  bore_m: 0.137
  stroke_m: 0.1778
  rod_length_m: 0.28
  pin_offset_m: 0.0
  speed_rpm: 1800.0
cylinder_pressure:
  source: synthetic
  csv_path: \"\"
  synthetic:
    mode: firing
    intake_pressure_pa: 2.0e5
    exhaust_pressure_pa: 1.8e5
    peak_pressure_pa: 1.5e7
    compression_ratio: 16.5
    combustion_start_deg: -8.0
    combustion_duration_deg: 60.0
    wiebe_a: 5.0
    wiebe_m: 2.0
    polytropic_exponent: 1.35
  model: MODEL_FLOW
piston_kinematics:
  source: slider_crank
  csv_path: \"\"
";

    /// [`EXAMPLE_YAML`] with the HD model block of the cylinder tests.
    fn example_yaml() -> String {
        EXAMPLE_YAML.replace("MODEL_FLOW", cylinder::tests::HD_MODEL_FLOW)
    }

    fn example() -> EngineCycleConfig {
        serde_yaml_ng::from_str(&example_yaml()).unwrap()
    }

    #[test]
    fn yaml_round_trip_and_cycle() {
        let cfg = example();
        let mut errs = Vec::new();
        cfg.check("", &mut errs);
        assert!(errs.is_empty(), "{errs:?}");
        let cycle = EngineCycle::from_config_without_files(&cfg)
            .unwrap()
            .unwrap();
        let omega = cycle.omega_rad_per_s();
        assert!((omega - 1800.0 * 2.0 * PI / 60.0).abs() < 1e-12);
        // Half a revolution later: BDC of intake.
        let t = PI / omega;
        let s = cycle.sample(t);
        assert!((s.crank_angle_rad - PI).abs() < 1e-12);
        assert!((s.piston.position_m - 0.1778).abs() < 1e-12);
        assert_eq!(s.engine_speed_rad_per_s, omega);
        // Unwrapped angle in the second cycle, same inputs as in the first.
        let later = cycle.sample(t + cycle.cycle_duration_s());
        assert!((later.crank_angle_rad - 5.0 * PI).abs() < 1e-9);
        assert!((later.cylinder_pressure_pa - s.cylinder_pressure_pa).abs() < 1e-6);
        let by_angle = cycle.sample_at_angle(2.0 * PI);
        assert!((by_angle.time_s - 2.0 * PI / omega).abs() < 1e-15);
        assert!(by_angle.cylinder_pressure_pa > 50e5);
        let shifted = cycle.clone().with_start_crank_angle_rad(PI).unwrap();
        assert!((shifted.sample(0.0).piston.position_m - 0.1778).abs() < 1e-12);
        assert!(cycle.with_start_crank_angle_rad(f64::NAN).is_err());
    }

    #[test]
    fn missing_and_unknown_keys_are_errors() {
        let yaml = example_yaml();
        let missing = yaml.replace("  pin_offset_m: 0.0\n", "");
        let err = serde_yaml_ng::from_str::<EngineCycleConfig>(&missing).unwrap_err();
        assert!(err.to_string().contains("pin_offset_m"), "{err}");
        let unknown = yaml.replace("  speed_rpm: 1800.0\n", "  speed_rpm: 1800.0\n  foo: 1\n");
        let err = serde_yaml_ng::from_str::<EngineCycleConfig>(&unknown).unwrap_err();
        assert!(err.to_string().contains("foo"), "{err}");
        let missing_syn = yaml.replace("    wiebe_m: 2.0\n", "");
        assert!(serde_yaml_ng::from_str::<EngineCycleConfig>(&missing_syn).is_err());
        let bad_enum = yaml.replace("mode: firing", "mode: Firing");
        assert!(serde_yaml_ng::from_str::<EngineCycleConfig>(&bad_enum).is_err());
    }

    #[test]
    fn check_reports_paths() {
        let mut cfg = example();
        cfg.engine.bore_m = -0.1;
        cfg.engine.speed_rpm = 0.0;
        cfg.piston_kinematics.source = KinematicsSourceKind::Csv;
        cfg.cylinder_pressure.synthetic.peak_pressure_pa = 1.0e5;
        let mut errs = Vec::new();
        cfg.check("ringpack", &mut errs);
        let paths: Vec<&str> = errs.iter().map(|e| e.path.as_str()).collect();
        for p in [
            "ringpack.engine.bore_m",
            "ringpack.engine.pin_offset_m",
            "ringpack.engine.speed_rpm",
            "ringpack.piston_kinematics.csv_path",
            "ringpack.cylinder_pressure.synthetic.peak_pressure_pa",
        ] {
            assert!(paths.contains(&p), "{p} missing in {paths:?}");
        }
        let bore = errs.iter().find(|e| e.path.ends_with("bore_m")).unwrap();
        assert_eq!(bore.message, "must be in (0.01, 1] m, got -0.1");
        assert_eq!(
            bore.to_string(),
            "ringpack.engine.bore_m: must be in (0.01, 1] m, got -0.1"
        );

        // Cross-block: firing peak below the motored peak.
        let mut cfg = example();
        cfg.cylinder_pressure.synthetic.peak_pressure_pa = 40e5;
        let mut errs = Vec::new();
        cfg.check("", &mut errs);
        assert_eq!(errs.len(), 1, "{errs:?}");
        assert_eq!(errs[0].path, "cylinder_pressure.synthetic.peak_pressure_pa");
        // Unused synthetic block is not checked.
        cfg.cylinder_pressure.source = PressureSourceKind::Csv;
        cfg.cylinder_pressure.csv_path = "p.csv".into();
        let mut errs = Vec::new();
        cfg.check("", &mut errs);
        assert!(errs.is_empty(), "{errs:?}");
    }

    #[test]
    fn new_rejects_bad_speed() {
        let cfg = example();
        let g = cfg.engine.slider_crank();
        let p = PressureSource::synthetic(&cfg.cylinder_pressure.synthetic, &g).unwrap();
        let err = EngineCycle::new(p, KinematicsSource::SliderCrank(g), -5.0).unwrap_err();
        assert_eq!(err, EngineError::InvalidSpeed { speed_rpm: -5.0 });
    }
}
