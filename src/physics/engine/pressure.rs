//! Synthetic cylinder-pressure cycle (firing or motored), precomputed on a fine table.
//!
//! # Model
//!
//! Crank angle `theta` in degrees, 0 = TDC at the start of intake, 360 = firing TDC. The
//! cylinder volume is `V = V_c + A x(theta)` with `x` from the [`SliderCrank`], `A` the
//! piston area and the clearance volume `V_c = A travel / (CR - 1)`, so
//! `V_max / V_c = CR` exactly. The core (unblended) phases are:
//!
//! 1. intake, 0 to 180 deg: `p = p_intake`;
//! 2. compression from IVC (taken at BDC, 180 deg): `p = p_intake (V(180) / V)^n`;
//! 3. firing only, from `360 + combustion_start_deg`: single-zone first law
//!    `dp/dtheta = (n - 1) / V dQ/dtheta - n p / V dV/dtheta` with a Wiebe heat release
//!    `x_b = 1 - exp(-a ((theta - theta_s) / dtheta)^(m + 1))`, `dQ = Q_total dx_b`; the
//!    effective ratio of specific heats is the polytropic exponent `n`, which folds the
//!    wall heat loss into `n` (an assumption, not in the thesis, which uses a measured
//!    trace). `Q_total` is found by bisection so that the cycle peak equals
//!    `peak_pressure_pa` (relative tolerance [`PEAK_REL_TOL`]). Integrated with RK4 at
//!    [`TABLE_STEP_DEG`] / [`RK4_SUBSTEPS`];
//! 4. motored: `p = p_intake (V(180) / V)^n` through compression and expansion, with
//!    `n = ln(peak / p_intake) / ln(V(180) / V_c)` so the peak at 360 deg is exact;
//! 5. expansion continues to EVO, taken at BDC (540 deg); then blowdown to
//!    `p_exhaust`, exhaust stroke at `p_exhaust`, and the switch back to `p_intake`
//!    around TDC (720 = 0 deg).
//!
//! # Blending (continuity)
//!
//! Each switch between two phase curves `p_a -> p_b` is a cosine blend
//! `p = (1 - w) p_a + w p_b`, `w = (1 - cos(pi (theta - theta_0) / W)) / 2`, over a window
//! `W` centred on the switch angle; `w` has zero slope at both ends, so the trace is C1
//! wherever the phase curves are:
//!
//! - blowdown, centred on EVO = 540 deg, width [`BLOWDOWN_WINDOW_DEG`];
//! - exhaust to intake, centred on 720 (= 0) deg, width [`GAS_EXCHANGE_WINDOW_DEG`];
//! - intake to compression, centred on IVC = 180 deg, width [`IVC_WINDOW_DEG`].
//!
//! # Evaluation
//!
//! The blended trace is tabulated at construction on a uniform grid of
//! [`TABLE_STEP_DEG`] over 720 deg and evaluated by periodic cubic Hermite interpolation
//! with central-difference slopes (C1, O(1) per call, no allocation).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::kinematics::SliderCrank;
use super::{check_range_closed, check_range_open_closed, join, EngineError, FieldError};

/// Width of the blowdown blend centred on EVO (540 deg), deg.
pub const BLOWDOWN_WINDOW_DEG: f64 = 40.0;
/// Width of the exhaust-to-intake blend centred on gas-exchange TDC (720 = 0 deg), deg.
pub const GAS_EXCHANGE_WINDOW_DEG: f64 = 30.0;
/// Width of the intake-to-compression blend centred on IVC (180 deg), deg.
pub const IVC_WINDOW_DEG: f64 = 30.0;
/// Spacing of the precomputed pressure table, deg.
pub const TABLE_STEP_DEG: f64 = 0.1;
/// RK4 substeps per table step in the firing heat-release integration.
pub const RK4_SUBSTEPS: usize = 4;
/// Relative tolerance on the firing peak pressure reached by the heat-release search.
pub const PEAK_REL_TOL: f64 = 1e-6;

/// Number of table intervals over one 720-deg cycle.
const N_TABLE: usize = 7200;
/// Cycle length, deg.
const CYCLE_DEG: f64 = 720.0;
/// Cycle length, rad.
const CYCLE_RAD: f64 = 4.0 * PI;

/// Whether the synthetic cycle burns fuel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureMode {
    /// Compression, Wiebe heat release, expansion.
    Firing,
    /// Compression and expansion only; the polytropic exponent is chosen to hit the peak.
    Motored,
}

/// Parameters of the synthetic pressure cycle (config block
/// `cylinder_pressure.synthetic`). Every key is required in both modes so the config is
/// uniform; in `motored` mode the Wiebe parameters and `polytropic_exponent` are ignored
/// (and not range-checked).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SyntheticPressure {
    /// Firing or motored.
    pub mode: PressureMode,
    /// Intake (manifold) pressure, Pa: intake stroke and start of compression.
    pub intake_pressure_pa: f64,
    /// Exhaust back pressure, Pa: exhaust stroke.
    pub exhaust_pressure_pa: f64,
    /// Target peak cylinder pressure of the cycle, Pa.
    pub peak_pressure_pa: f64,
    /// Geometric compression ratio `V_max / V_c`, dimensionless, > 1.
    pub compression_ratio: f64,
    /// Firing: start of combustion relative to firing TDC (360 deg), deg; negative =
    /// before TDC. Range [-90, 90].
    pub combustion_start_deg: f64,
    /// Firing: Wiebe combustion duration, deg, in (0, 180]; combustion must end by EVO
    /// (`combustion_start_deg + combustion_duration_deg <= 180`).
    pub combustion_duration_deg: f64,
    /// Firing: Wiebe efficiency parameter `a`, dimensionless (typically 5), in (0, 50].
    pub wiebe_a: f64,
    /// Firing: Wiebe form factor `m`, dimensionless (typically 2), in [0, 10].
    pub wiebe_m: f64,
    /// Firing: polytropic exponent for compression and expansion, used as the effective
    /// ratio of specific heats in the heat release, dimensionless, in (1, 1.67].
    pub polytropic_exponent: f64,
}

impl SyntheticPressure {
    /// Pushes a [`FieldError`] for every out-of-range field, paths `"{path}.<field>"`.
    ///
    /// Ranges: pressures in (0, 1e7] Pa for intake and exhaust, peak above both and at
    /// most 1e9 Pa, compression ratio in (1, 50]; firing parameters as documented on the
    /// fields. The peak-versus-motored-peak condition needs the geometry and is checked by
    /// [`super::EngineCycleConfig::check`] and [`SyntheticPressureCycle::new`].
    pub fn check(&self, path: &str, errs: &mut Vec<FieldError>) {
        let p_in = self.intake_pressure_pa;
        let p_ex = self.exhaust_pressure_pa;
        check_range_open_closed(
            errs,
            &join(path, "intake_pressure_pa"),
            p_in,
            0.0,
            1e7,
            "Pa",
        );
        check_range_open_closed(
            errs,
            &join(path, "exhaust_pressure_pa"),
            p_ex,
            0.0,
            1e7,
            "Pa",
        );
        let floor = p_in.max(p_ex);
        let peak = self.peak_pressure_pa;
        if !(peak > floor && peak <= 1e9) {
            errs.push(FieldError {
                path: join(path, "peak_pressure_pa"),
                message: format!("must be in (max(intake, exhaust) = {floor}, 1e9] Pa, got {peak}"),
            });
        }
        check_range_open_closed(
            errs,
            &join(path, "compression_ratio"),
            self.compression_ratio,
            1.0,
            50.0,
            "",
        );
        if self.mode == PressureMode::Firing {
            let start = self.combustion_start_deg;
            let dur = self.combustion_duration_deg;
            check_range_closed(
                errs,
                &join(path, "combustion_start_deg"),
                start,
                -90.0,
                90.0,
                "deg",
            );
            check_range_open_closed(
                errs,
                &join(path, "combustion_duration_deg"),
                dur,
                0.0,
                180.0,
                "deg",
            );
            if start.is_finite() && dur.is_finite() && start + dur > 180.0 {
                errs.push(FieldError {
                    path: join(path, "combustion_duration_deg"),
                    message: format!(
                        "combustion must end by EVO (540 deg): combustion_start_deg + \
                         combustion_duration_deg must be <= 180 deg, got {start} + {dur}"
                    ),
                });
            }
            check_range_open_closed(errs, &join(path, "wiebe_a"), self.wiebe_a, 0.0, 50.0, "");
            check_range_closed(errs, &join(path, "wiebe_m"), self.wiebe_m, 0.0, 10.0, "");
            check_range_open_closed(
                errs,
                &join(path, "polytropic_exponent"),
                self.polytropic_exponent,
                1.0,
                1.67,
                "",
            );
        }
    }

    /// Motored peak pressure `p_intake (V(180) / V_c)^n` for the firing exponent, Pa:
    /// the firing target must exceed it. `None` if the geometry is invalid.
    pub fn motored_peak_pa(&self, geometry: &SliderCrank) -> Option<f64> {
        let v = Volume::new(geometry, self.compression_ratio).ok()?;
        let ratio = v.at_deg(180.0) / v.clearance_m3;
        Some(self.intake_pressure_pa * ratio.powf(self.polytropic_exponent))
    }
}

/// Cylinder volume from the slider crank and the compression ratio.
#[derive(Debug, Clone, Copy)]
struct Volume {
    geometry: SliderCrank,
    area_m2: f64,
    clearance_m3: f64,
}

impl Volume {
    fn new(geometry: &SliderCrank, compression_ratio: f64) -> Result<Self, EngineError> {
        geometry.validate()?;
        if !(compression_ratio > 1.0 && compression_ratio.is_finite()) {
            return Err(EngineError::InvalidPressureParameter {
                name: "compression_ratio",
                value: compression_ratio,
            });
        }
        let area_m2 = geometry.piston_area_m2();
        Ok(Self {
            geometry: *geometry,
            area_m2,
            clearance_m3: area_m2 * geometry.piston_travel_m() / (compression_ratio - 1.0),
        })
    }

    /// Volume, m³, and dV/dtheta, m³/rad, at `deg`.
    fn with_slope(&self, deg: f64) -> (f64, f64) {
        let s = self.geometry.piston(deg.to_radians(), 1.0);
        // d(position)/dtheta = -velocity at omega = 1.
        (
            self.clearance_m3 + self.area_m2 * s.position_m,
            -self.area_m2 * s.velocity_m_per_s,
        )
    }

    fn at_deg(&self, deg: f64) -> f64 {
        self.with_slope(deg).0
    }
}

/// Cosine blend weight from 0 (before the window) to 1 (after), window centred on
/// `centre_deg` with width `width_deg`.
fn blend_weight(deg: f64, centre_deg: f64, width_deg: f64) -> f64 {
    let s = (deg - (centre_deg - 0.5 * width_deg)) / width_deg;
    if s <= 0.0 {
        0.0
    } else if s >= 1.0 {
        1.0
    } else {
        0.5 * (1.0 - (PI * s).cos())
    }
}

/// Wiebe heat-release shape: rate dx_b/dtheta, 1/deg.
#[derive(Debug, Clone, Copy)]
struct Wiebe {
    start_deg: f64,
    duration_deg: f64,
    a: f64,
    m: f64,
}

impl Wiebe {
    fn rate_per_deg(&self, deg: f64) -> f64 {
        let s = (deg - self.start_deg) / self.duration_deg;
        if s <= 0.0 {
            return 0.0;
        }
        let sm = s.powf(self.m);
        self.a * (self.m + 1.0) / self.duration_deg * sm * (-self.a * sm * s).exp()
    }
}

/// The compression/combustion/expansion curve from IVC to the end of the blowdown
/// window, tabulated at the table grid: index `k` is at `ivc_deg + k * TABLE_STEP_DEG`.
struct ClosedCycle {
    first_index: usize,
    pressures_pa: Vec<f64>,
}

/// Table index range of the closed-cycle curve: from the start of the IVC blend to the
/// end of the blowdown blend.
fn closed_cycle_index_range() -> (usize, usize) {
    let first = ((180.0 - 0.5 * IVC_WINDOW_DEG) / TABLE_STEP_DEG).round() as usize;
    let last = ((540.0 + 0.5 * BLOWDOWN_WINDOW_DEG) / TABLE_STEP_DEG).round() as usize;
    (first, last)
}

fn grid_deg(i: usize) -> f64 {
    i as f64 * TABLE_STEP_DEG
}

/// Polytropic curve from IVC: `p_in (V(180) / V)^n` on the closed-cycle grid.
fn polytropic_cycle(vol: &Volume, p_in: f64, n: f64) -> ClosedCycle {
    let (first, last) = closed_cycle_index_range();
    let v_ivc = vol.at_deg(180.0);
    let pressures_pa = (first..=last)
        .map(|i| p_in * (v_ivc / vol.at_deg(grid_deg(i))).powf(n))
        .collect();
    ClosedCycle {
        first_index: first,
        pressures_pa,
    }
}

/// Firing curve for total heat `q_j`: polytropic until combustion start, then the
/// first-law ODE with Wiebe heat release, RK4.
fn firing_cycle(vol: &Volume, p_in: f64, n: f64, wiebe: &Wiebe, q_j: f64) -> ClosedCycle {
    let mut cycle = polytropic_cycle(vol, p_in, n);
    let first = cycle.first_index;
    let v_ivc = vol.at_deg(180.0);
    // First grid node at or before the combustion start; the ODE starts there (the Wiebe
    // rate is zero before the start, so the result is independent of this choice).
    let k0 = (((wiebe.start_deg / TABLE_STEP_DEG).floor() as usize).max(first)) - first;
    let deg0 = grid_deg(first + k0);
    let mut p = p_in * (v_ivc / vol.at_deg(deg0)).powf(n);
    // dp/dtheta per degree.
    let rhs = |deg: f64, p: f64| -> f64 {
        let (v, dv_drad) = vol.with_slope(deg);
        let dq_ddeg = q_j * wiebe.rate_per_deg(deg);
        let dv_ddeg = dv_drad * (PI / 180.0);
        ((n - 1.0) * dq_ddeg - n * p * dv_ddeg) / v
    };
    let h = TABLE_STEP_DEG / RK4_SUBSTEPS as f64;
    let len = cycle.pressures_pa.len();
    for k in k0..len {
        cycle.pressures_pa[k] = p;
        let mut deg = grid_deg(first + k);
        for _ in 0..RK4_SUBSTEPS {
            let k1 = rhs(deg, p);
            let k2 = rhs(deg + 0.5 * h, p + 0.5 * h * k1);
            let k3 = rhs(deg + 0.5 * h, p + 0.5 * h * k2);
            let k4 = rhs(deg + h, p + h * k3);
            p += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            deg += h;
        }
    }
    cycle
}

/// Peak of the closed-cycle curve before the blowdown (the blend only lowers it), Pa.
fn closed_peak(cycle: &ClosedCycle) -> f64 {
    cycle.pressures_pa.iter().copied().fold(f64::MIN, f64::max)
}

/// A synthetic pressure cycle ready to evaluate: see the [module docs](self).
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticPressureCycle {
    params: SyntheticPressure,
    /// Pressure at `i * TABLE_STEP_DEG`, Pa, `i in 0..N_TABLE`.
    table_pa: Vec<f64>,
    /// d(pressure)/d(table index) at the nodes, Pa per step.
    slope_pa_per_step: Vec<f64>,
    /// Polytropic exponent used for compression and expansion, dimensionless.
    polytropic_exponent: f64,
    /// Total Wiebe heat release per cycle, J (0 when motored).
    heat_release_j: f64,
}

impl SyntheticPressureCycle {
    /// Builds the cycle for `params` on the volume of `geometry`: solves for the firing
    /// heat release (or the motored exponent) and tabulates the blended trace.
    ///
    /// Errors: invalid geometry or parameters, a firing target peak not above the motored
    /// peak, or a heat release search that does not bracket the target.
    pub fn new(params: &SyntheticPressure, geometry: &SliderCrank) -> Result<Self, EngineError> {
        let mut errs = Vec::new();
        params.check("synthetic", &mut errs);
        if let Some(e) = errs.into_iter().next() {
            return Err(EngineError::InvalidConfig(e));
        }
        let vol = Volume::new(geometry, params.compression_ratio)?;
        let p_in = params.intake_pressure_pa;
        let target = params.peak_pressure_pa;
        let ratio = vol.at_deg(180.0) / vol.clearance_m3;
        let (cycle, n, q) = match params.mode {
            PressureMode::Motored => {
                let n = (target / p_in).ln() / ratio.ln();
                (polytropic_cycle(&vol, p_in, n), n, 0.0)
            }
            PressureMode::Firing => {
                let n = params.polytropic_exponent;
                let motored_peak_pa = p_in * ratio.powf(n);
                if target <= motored_peak_pa {
                    return Err(EngineError::PeakBelowMotored {
                        peak_pressure_pa: target,
                        motored_peak_pa,
                    });
                }
                let wiebe = Wiebe {
                    start_deg: 360.0 + params.combustion_start_deg,
                    duration_deg: params.combustion_duration_deg,
                    a: params.wiebe_a,
                    m: params.wiebe_m,
                };
                let (cycle, q) = solve_heat_release(&vol, p_in, n, &wiebe, target)?;
                (cycle, n, q)
            }
        };
        let table_pa = blend_table(params, &cycle);
        let slope_pa_per_step = (0..N_TABLE)
            .map(|i| 0.5 * (table_pa[(i + 1) % N_TABLE] - table_pa[(i + N_TABLE - 1) % N_TABLE]))
            .collect();
        Ok(Self {
            params: *params,
            table_pa,
            slope_pa_per_step,
            polytropic_exponent: n,
            heat_release_j: q,
        })
    }

    /// Cylinder pressure, Pa, at `crank_angle_rad` (any real value; periodic in 4 pi).
    /// Cubic Hermite interpolation of the table; NaN for a non-finite angle.
    pub fn pressure_pa(&self, crank_angle_rad: f64) -> f64 {
        self.interpolate(crank_angle_rad).0
    }

    /// d(pressure)/d(crank angle), Pa/rad, of the interpolant at `crank_angle_rad`.
    pub fn pressure_slope_pa_per_rad(&self, crank_angle_rad: f64) -> f64 {
        self.interpolate(crank_angle_rad).1
    }

    /// Value and slope (Pa, Pa/rad) of the periodic Hermite interpolant.
    fn interpolate(&self, crank_angle_rad: f64) -> (f64, f64) {
        periodic_hermite(&self.table_pa, &self.slope_pa_per_step, crank_angle_rad)
    }

    /// The parameters this cycle was built from.
    pub fn params(&self) -> &SyntheticPressure {
        &self.params
    }

    /// Polytropic exponent used (the configured one when firing, the fitted one when
    /// motored), dimensionless.
    pub fn polytropic_exponent(&self) -> f64 {
        self.polytropic_exponent
    }

    /// Total Wiebe heat release per cycle found by the peak search, J (0 when motored).
    pub fn heat_release_j(&self) -> f64 {
        self.heat_release_j
    }

    /// Table nodes `(crank_angle_deg, pressure_pa)` over one cycle, `TABLE_STEP_DEG` apart
    /// from 0 deg (for plots and tests).
    pub fn table(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.table_pa
            .iter()
            .enumerate()
            .map(|(i, &p)| (grid_deg(i), p))
    }
}

/// Value and slope (per rad) of the periodic cubic Hermite interpolant of `table` (nodes
/// evenly spaced over one 4 pi cycle from angle 0) with node slopes `slope_per_step`
/// (value change per node interval) at `crank_angle_rad`; NaN for a non-finite angle.
pub(crate) fn periodic_hermite(
    table: &[f64],
    slope_per_step: &[f64],
    crank_angle_rad: f64,
) -> (f64, f64) {
    if !crank_angle_rad.is_finite() {
        return (f64::NAN, f64::NAN);
    }
    let n = table.len();
    let steps = crank_angle_rad.rem_euclid(CYCLE_RAD) / CYCLE_RAD * n as f64;
    let i = (steps.floor() as usize).min(n - 1);
    let t = (steps - i as f64).clamp(0.0, 1.0);
    let j = (i + 1) % n;
    let (p0, p1) = (table[i], table[j]);
    let (m0, m1) = (slope_per_step[i], slope_per_step[j]);
    let t2 = t * t;
    let t3 = t2 * t;
    let value = (2.0 * t3 - 3.0 * t2 + 1.0) * p0
        + (t3 - 2.0 * t2 + t) * m0
        + (-2.0 * t3 + 3.0 * t2) * p1
        + (t3 - t2) * m1;
    let d_dt = (6.0 * t2 - 6.0 * t) * p0
        + (3.0 * t2 - 4.0 * t + 1.0) * m0
        + (-6.0 * t2 + 6.0 * t) * p1
        + (3.0 * t2 - 2.0 * t) * m1;
    let steps_per_rad = n as f64 / CYCLE_RAD;
    (value, d_dt * steps_per_rad)
}

/// Bisection on the total heat so that the firing peak equals `target`.
fn solve_heat_release(
    vol: &Volume,
    p_in: f64,
    n: f64,
    wiebe: &Wiebe,
    target: f64,
) -> Result<(ClosedCycle, f64), EngineError> {
    // Scale of the heat: the internal energy change that would raise p by `target` at V_c.
    let q_scale = target * vol.clearance_m3 / (n - 1.0);
    let mut q_lo = 0.0;
    let mut q_hi = q_scale;
    let mut hi_cycle = firing_cycle(vol, p_in, n, wiebe, q_hi);
    let mut doublings = 0;
    while closed_peak(&hi_cycle) < target {
        doublings += 1;
        if doublings > 60 {
            return Err(EngineError::HeatReleaseNotBracketed {
                peak_pressure_pa: target,
                reached_pa: closed_peak(&hi_cycle),
                heat_release_j: q_hi,
            });
        }
        q_lo = q_hi;
        q_hi *= 2.0;
        hi_cycle = firing_cycle(vol, p_in, n, wiebe, q_hi);
    }
    let mut best = (hi_cycle, q_hi);
    for _ in 0..200 {
        let q_mid = 0.5 * (q_lo + q_hi);
        let cycle = firing_cycle(vol, p_in, n, wiebe, q_mid);
        let peak = closed_peak(&cycle);
        let done = ((peak - target) / target).abs() <= PEAK_REL_TOL;
        if peak < target {
            q_lo = q_mid;
        } else {
            q_hi = q_mid;
        }
        best = (cycle, q_mid);
        if done {
            break;
        }
    }
    Ok(best)
}

/// Builds the full blended table from the closed-cycle curve.
fn blend_table(params: &SyntheticPressure, cycle: &ClosedCycle) -> Vec<f64> {
    let p_in = params.intake_pressure_pa;
    let p_ex = params.exhaust_pressure_pa;
    let (first, last) = closed_cycle_index_range();
    (0..N_TABLE)
        .map(|i| {
            let deg = grid_deg(i);
            if i < first {
                // Exhaust -> intake blend around 0/720 and the intake stroke. Angles just
                // below 720 are not in this branch; the window's first half is handled
                // below via `deg - CYCLE_DEG`.
                let w = blend_weight(deg, 0.0, GAS_EXCHANGE_WINDOW_DEG);
                (1.0 - w) * p_ex + w * p_in
            } else if i <= last {
                let p_closed = cycle.pressures_pa[i - cycle.first_index];
                let w_ivc = blend_weight(deg, 180.0, IVC_WINDOW_DEG);
                let w_bd = blend_weight(deg, 540.0, BLOWDOWN_WINDOW_DEG);
                let p = (1.0 - w_ivc) * p_in + w_ivc * p_closed;
                (1.0 - w_bd) * p + w_bd * p_ex
            } else {
                let w = blend_weight(deg - CYCLE_DEG, 0.0, GAS_EXCHANGE_WINDOW_DEG);
                (1.0 - w) * p_ex + w * p_in
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry(pin_offset_m: f64) -> SliderCrank {
        SliderCrank {
            bore_m: 0.137,
            stroke_m: 0.1778,
            rod_length_m: 0.28,
            pin_offset_m,
        }
    }

    pub(crate) fn firing() -> SyntheticPressure {
        SyntheticPressure {
            mode: PressureMode::Firing,
            intake_pressure_pa: 2.0e5,
            exhaust_pressure_pa: 1.8e5,
            peak_pressure_pa: 150e5,
            compression_ratio: 16.5,
            combustion_start_deg: -8.0,
            combustion_duration_deg: 60.0,
            wiebe_a: 5.0,
            wiebe_m: 2.0,
            polytropic_exponent: 1.35,
        }
    }

    fn motored() -> SyntheticPressure {
        SyntheticPressure {
            mode: PressureMode::Motored,
            peak_pressure_pa: 60e5,
            ..firing()
        }
    }

    /// Fine sampling (0.01 deg) of the interpolant over one cycle.
    fn fine_samples(c: &SyntheticPressureCycle) -> Vec<(f64, f64)> {
        (0..72_000)
            .map(|k| {
                let deg = k as f64 * 0.01;
                (deg, c.pressure_pa(deg.to_radians()))
            })
            .collect()
    }

    fn peak(samples: &[(f64, f64)]) -> (f64, f64) {
        samples
            .iter()
            .copied()
            .fold((0.0, f64::MIN), |a, b| if b.1 > a.1 { b } else { a })
    }

    #[test]
    fn firing_peak_matches_target_after_tdc() {
        for e in [0.0, 0.002] {
            let c = SyntheticPressureCycle::new(&firing(), &geometry(e)).unwrap();
            let (deg, p) = peak(&fine_samples(&c));
            let target = firing().peak_pressure_pa;
            assert!(((p - target) / target).abs() < 1e-3, "peak {p} vs {target}");
            assert!(deg > 360.0 && deg < 400.0, "peak at {deg} deg");
            assert!(c.heat_release_j() > 0.0);
        }
    }

    #[test]
    fn motored_peak_matches_target_at_tdc() {
        let c = SyntheticPressureCycle::new(&motored(), &geometry(0.0)).unwrap();
        let (deg, p) = peak(&fine_samples(&c));
        let target = motored().peak_pressure_pa;
        assert!(((p - target) / target).abs() < 1e-3, "peak {p} vs {target}");
        assert!((deg - 360.0).abs() < 0.5, "peak at {deg} deg");
        assert!(c.polytropic_exponent() > 1.0 && c.polytropic_exponent() < 1.5);
        assert_eq!(c.heat_release_j(), 0.0);
    }

    #[test]
    fn continuous_positive_periodic() {
        for params in [firing(), motored()] {
            let c = SyntheticPressureCycle::new(&params, &geometry(0.0)).unwrap();
            let samples = fine_samples(&c);
            assert!(samples.iter().all(|&(_, p)| p > 0.0 && p.is_finite()));
            // Max jump between 0.1-deg neighbours, including across 720 -> 0.
            let mut max_jump: f64 = 0.0;
            for k in 0..7200 {
                let a = (k as f64 * 0.1).to_radians();
                let b = ((k + 1) as f64 * 0.1).to_radians();
                max_jump = max_jump.max((c.pressure_pa(b) - c.pressure_pa(a)).abs());
            }
            // The steepest part of the cycle (combustion) rises by well under 1 % of the
            // peak per 0.1 deg; a step would show up as a jump of order the pressure.
            assert!(
                max_jump < 0.01 * params.peak_pressure_pa,
                "max jump {max_jump} Pa"
            );
            // Inside the blend windows (IVC, blowdown, gas-exchange TDC) the steps are
            // those of a cosine blend over the window: below 10 kPa per 0.1 deg here.
            for (lo, hi) in [(150.0, 210.0), (500.0, 580.0), (690.0, 750.0)] {
                let mut k = lo;
                let mut jump: f64 = 0.0;
                while k < hi {
                    let a = f64::to_radians(k);
                    let b = f64::to_radians(k + 0.1);
                    jump = jump.max((c.pressure_pa(b) - c.pressure_pa(a)).abs());
                    k += 0.1;
                }
                assert!(jump < 1e4, "jump {jump} Pa in [{lo}, {hi}] deg");
            }
            for deg in [0.0, 13.7, 179.9, 365.2, 540.0, 719.95] {
                let th = f64::to_radians(deg);
                let p = c.pressure_pa(th);
                for k in [-2.0, -1.0, 1.0, 3.0] {
                    let q = c.pressure_pa(th + k * CYCLE_RAD);
                    assert!((p - q).abs() <= 1e-9 * p, "periodicity at {deg} deg");
                }
            }
            // Gas-exchange pressures away from the blend windows.
            let p_in = params.intake_pressure_pa;
            let p_ex = params.exhaust_pressure_pa;
            assert!((c.pressure_pa(90f64.to_radians()) - p_in).abs() < 1e-9 * p_in);
            assert!((c.pressure_pa(630f64.to_radians()) - p_ex).abs() < 1e-9 * p_ex);
            assert!(c.pressure_pa(f64::NAN).is_nan());
        }
    }

    #[test]
    fn slope_matches_finite_difference() {
        let c = SyntheticPressureCycle::new(&firing(), &geometry(0.0)).unwrap();
        for deg in [10.0, 181.0, 300.0, 362.03, 375.0, 541.0, 715.0] {
            let th = f64::to_radians(deg);
            let h = 1e-6;
            let fd = (c.pressure_pa(th + h) - c.pressure_pa(th - h)) / (2.0 * h);
            let s = c.pressure_slope_pa_per_rad(th);
            assert!(
                (s - fd).abs() < 1e-4 * (fd.abs() + 1e5),
                "{deg}: {s} vs {fd}"
            );
        }
    }

    #[test]
    fn rejects_peak_below_motored() {
        let mut p = firing();
        p.peak_pressure_pa = 30e5;
        let err = SyntheticPressureCycle::new(&p, &geometry(0.0)).unwrap_err();
        assert!(
            matches!(err, EngineError::PeakBelowMotored { peak_pressure_pa, motored_peak_pa }
                if peak_pressure_pa == 30e5 && motored_peak_pa > 30e5),
            "{err:?}"
        );
    }

    #[test]
    fn check_names_paths() {
        let mut p = firing();
        p.intake_pressure_pa = -1.0;
        p.compression_ratio = 0.9;
        p.combustion_start_deg = 100.0;
        p.combustion_duration_deg = 100.0;
        p.wiebe_m = f64::NAN;
        let mut errs = Vec::new();
        p.check("cylinder_pressure.synthetic", &mut errs);
        let paths: Vec<&str> = errs.iter().map(|e| e.path.as_str()).collect();
        for f in [
            "intake_pressure_pa",
            "compression_ratio",
            "combustion_start_deg",
            "combustion_duration_deg",
            "wiebe_m",
        ] {
            let full = format!("cylinder_pressure.synthetic.{f}");
            assert!(paths.contains(&full.as_str()), "{f} missing in {paths:?}");
        }
        assert!(errs[0].message.contains("got -1"), "{}", errs[0].message);
        // Motored mode ignores the firing-only fields.
        let mut m = motored();
        m.wiebe_m = f64::NAN;
        let mut errs = Vec::new();
        m.check("s", &mut errs);
        assert!(errs.is_empty(), "{errs:?}");
    }
}
