//! Measured (tabulated) engine-cycle inputs: periodic linear interpolation over 720 deg.
//!
//! These types hold already-parsed data; reading them from CSV files is in
//! `crate::io::trace` (physics does no I/O).

use std::f64::consts::PI;

use super::kinematics::PistonState;
use super::EngineError;

/// Cycle length, rad.
const CYCLE_RAD: f64 = 4.0 * PI;
/// Cycle length, deg.
const CYCLE_DEG: f64 = 720.0;

/// Crank angles of a periodic table, rad, with the segment lookup.
#[derive(Debug, Clone, PartialEq)]
struct PeriodicAngles {
    /// Strictly increasing, spanning at most 4 pi.
    angles_rad: Vec<f64>,
}

impl PeriodicAngles {
    /// Validates angles given in degrees: at least 2, finite, strictly increasing,
    /// `last - first <= 720`.
    fn new(angles_deg: &[f64]) -> Result<Self, EngineError> {
        if angles_deg.len() < 2 {
            return Err(EngineError::TraceTooShort {
                rows: angles_deg.len(),
            });
        }
        for (index, &a) in angles_deg.iter().enumerate() {
            if !a.is_finite() {
                return Err(EngineError::TraceNonFinite {
                    index,
                    column: "crank_angle_deg",
                    value: a,
                });
            }
        }
        for (index, w) in angles_deg.windows(2).enumerate() {
            // Finite (checked above), so `<=` is the negation of `>`.
            if w[1] <= w[0] {
                return Err(EngineError::TraceAngleNotIncreasing {
                    index: index + 1,
                    previous_deg: w[0],
                    angle_deg: w[1],
                });
            }
        }
        let span_deg = angles_deg[angles_deg.len() - 1] - angles_deg[0];
        if span_deg > CYCLE_DEG {
            return Err(EngineError::TraceSpanTooLarge { span_deg });
        }
        Ok(Self {
            angles_rad: angles_deg.iter().map(|a| a.to_radians()).collect(),
        })
    }

    /// Segment `(i, j, t)`: value = `(1 - t) v[i] + t v[j]`. `None` for a non-finite angle.
    fn locate(&self, crank_angle_rad: f64) -> Option<(usize, usize, f64)> {
        if !crank_angle_rad.is_finite() {
            return None;
        }
        let a = &self.angles_rad;
        let n = a.len();
        let first = a[0];
        let last = a[n - 1];
        let th = first + (crank_angle_rad - first).rem_euclid(CYCLE_RAD);
        if th >= last {
            // Wrap-around segment from the last row to the first row + 4 pi.
            let gap = first + CYCLE_RAD - last;
            let t = if gap > 0.0 {
                ((th - last) / gap).clamp(0.0, 1.0)
            } else {
                0.0
            };
            return Some((n - 1, 0, t));
        }
        // First index with angle > th, in 1..n.
        let j = a.partition_point(|&x| x <= th).clamp(1, n - 1);
        let i = j - 1;
        let t = ((th - a[i]) / (a[j] - a[i])).clamp(0.0, 1.0);
        Some((i, j, t))
    }
}

fn lerp(v: &[f64], (i, j, t): (usize, usize, f64)) -> f64 {
    (1.0 - t) * v[i] + t * v[j]
}

fn check_finite(column: &'static str, values: &[f64]) -> Result<(), EngineError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(EngineError::TraceNonFinite {
            index,
            column,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// A tabulated cylinder-pressure cycle, periodically linearly interpolated over 720 deg.
#[derive(Debug, Clone, PartialEq)]
pub struct PressureTrace {
    angles: PeriodicAngles,
    pressures_pa: Vec<f64>,
}

impl PressureTrace {
    /// Builds a trace from rows `(crank_angle_deg, pressure_pa)`. The angles must be
    /// finite, strictly increasing, at least 2, and span at most 720 deg (any 720-wide
    /// window, e.g. [0, 720) or [-360, 360)); the pressures finite and positive. Between
    /// the last row and the first row + 720 deg the trace interpolates linearly.
    ///
    /// Error variants carry the 0-based row index.
    pub fn new(crank_angles_deg: &[f64], pressures_pa: &[f64]) -> Result<Self, EngineError> {
        check_lengths(crank_angles_deg.len(), pressures_pa.len())?;
        let angles = PeriodicAngles::new(crank_angles_deg)?;
        check_finite("pressure_pa", pressures_pa)?;
        if let Some(index) = pressures_pa.iter().position(|&p| p <= 0.0) {
            return Err(EngineError::TraceNonPositivePressure {
                index,
                pressure_pa: pressures_pa[index],
            });
        }
        Ok(Self {
            angles,
            pressures_pa: pressures_pa.to_vec(),
        })
    }

    /// Cylinder pressure, Pa, at `crank_angle_rad` (periodic in 4 pi); NaN for a
    /// non-finite angle.
    pub fn pressure_pa(&self, crank_angle_rad: f64) -> f64 {
        match self.angles.locate(crank_angle_rad) {
            Some(seg) => lerp(&self.pressures_pa, seg),
            None => f64::NAN,
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.pressures_pa.len()
    }

    /// Always false (a trace has at least 2 rows); for API completeness.
    pub fn is_empty(&self) -> bool {
        self.pressures_pa.is_empty()
    }
}

/// A tabulated piston-kinematics cycle (position, velocity, acceleration in the crate's
/// sign conventions), periodically linearly interpolated over 720 deg. The velocity and
/// acceleration are used as given: they must belong to the engine speed of the run.
#[derive(Debug, Clone, PartialEq)]
pub struct KinematicsTrace {
    angles: PeriodicAngles,
    position_m: Vec<f64>,
    velocity_m_per_s: Vec<f64>,
    acceleration_m_per_s2: Vec<f64>,
}

impl KinematicsTrace {
    /// Builds a trace from equally long columns: crank angle (deg, same rules as
    /// [`PressureTrace::new`]), position (m from TDC, positive towards the crank),
    /// velocity (m/s) and acceleration (m/s²), both positive towards the head. All finite.
    pub fn new(
        crank_angles_deg: &[f64],
        position_m: &[f64],
        velocity_m_per_s: &[f64],
        acceleration_m_per_s2: &[f64],
    ) -> Result<Self, EngineError> {
        let n = crank_angles_deg.len();
        check_lengths(n, position_m.len())?;
        check_lengths(n, velocity_m_per_s.len())?;
        check_lengths(n, acceleration_m_per_s2.len())?;
        let angles = PeriodicAngles::new(crank_angles_deg)?;
        check_finite("position_m", position_m)?;
        check_finite("velocity_m_per_s", velocity_m_per_s)?;
        check_finite("acceleration_m_per_s2", acceleration_m_per_s2)?;
        Ok(Self {
            angles,
            position_m: position_m.to_vec(),
            velocity_m_per_s: velocity_m_per_s.to_vec(),
            acceleration_m_per_s2: acceleration_m_per_s2.to_vec(),
        })
    }

    /// Piston state at `crank_angle_rad` (periodic in 4 pi); NaN fields for a non-finite
    /// angle.
    pub fn piston(&self, crank_angle_rad: f64) -> PistonState {
        match self.angles.locate(crank_angle_rad) {
            Some(seg) => PistonState {
                position_m: lerp(&self.position_m, seg),
                velocity_m_per_s: lerp(&self.velocity_m_per_s, seg),
                acceleration_m_per_s2: lerp(&self.acceleration_m_per_s2, seg),
            },
            None => PistonState {
                position_m: f64::NAN,
                velocity_m_per_s: f64::NAN,
                acceleration_m_per_s2: f64::NAN,
            },
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.position_m.len()
    }

    /// Always false (a trace has at least 2 rows); for API completeness.
    pub fn is_empty(&self) -> bool {
        self.position_m.is_empty()
    }
}

fn check_lengths(angles: usize, values: usize) -> Result<(), EngineError> {
    if angles == values {
        Ok(())
    } else {
        Err(EngineError::TraceLengthMismatch { angles, values })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn periodic_linear_interpolation() {
        let t = PressureTrace::new(&[0.0, 180.0, 360.0, 540.0], &[1.0, 2.0, 10.0, 3.0]).unwrap();
        let at = |deg: f64| t.pressure_pa(deg.to_radians());
        assert!((at(90.0) - 1.5).abs() < 1e-12);
        assert!((at(360.0) - 10.0).abs() < 1e-12);
        // Wrap segment 540 -> 720 (= 0).
        assert!((at(630.0) - 2.0).abs() < 1e-12);
        assert!((at(630.0 - 720.0) - 2.0).abs() < 1e-12);
        assert!((at(90.0 + 1440.0) - 1.5).abs() < 1e-12);
        assert!(at(f64::INFINITY).is_nan());
    }

    #[test]
    fn shifted_window_and_full_span() {
        let t = PressureTrace::new(&[-360.0, 0.0, 360.0], &[1.0, 3.0, 1.0]).unwrap();
        assert!((t.pressure_pa(180f64.to_radians()) - 2.0).abs() < 1e-12);
        assert!((t.pressure_pa(540f64.to_radians()) - 2.0).abs() < 1e-12);
        assert!((t.pressure_pa(720f64.to_radians()) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_data() {
        assert!(matches!(
            PressureTrace::new(&[0.0], &[1.0]),
            Err(EngineError::TraceTooShort { rows: 1 })
        ));
        assert!(matches!(
            PressureTrace::new(&[0.0, 10.0, 10.0], &[1.0, 1.0, 1.0]),
            Err(EngineError::TraceAngleNotIncreasing { index: 2, .. })
        ));
        assert!(matches!(
            PressureTrace::new(&[0.0, 721.0], &[1.0, 1.0]),
            Err(EngineError::TraceSpanTooLarge { .. })
        ));
        assert!(matches!(
            PressureTrace::new(&[0.0, 1.0], &[1.0, 0.0]),
            Err(EngineError::TraceNonPositivePressure { index: 1, .. })
        ));
        assert!(matches!(
            KinematicsTrace::new(&[0.0, 1.0], &[0.0, 1.0], &[0.0, f64::NAN], &[0.0, 0.0]),
            Err(EngineError::TraceNonFinite {
                index: 1,
                column: "velocity_m_per_s",
                ..
            })
        ));
    }
}
