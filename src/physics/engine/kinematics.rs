//! Exact offset slider-crank kinematics.
//!
//! # Geometry and sign conventions
//!
//! The crankshaft axis is the origin; the cylinder axis is parallel to `y`, with `+y`
//! towards the cylinder head. The piston pin moves on the line `x = e` (`e` =
//! [`SliderCrank::pin_offset_m`]). The crank pin is at `r (sin phi, cos phi)` with
//! `r = stroke_m / 2` and `phi` the geometric crank angle measured from `+y` in the
//! sense of rotation, so during `0 < phi < pi` the crank pin is on the `+x` side. The
//! piston pin height is then (exact, no series expansion)
//!
//! ```text
//! y(phi) = r cos(phi) + sqrt(l^2 - (e - r sin(phi))^2)
//! ```
//!
//! With a pin offset the top dead centre (crank and rod in line, `y` maximal) is not at
//! `phi = 0` but at `phi_0 = asin(e / (l + r))`. **The crank angle `theta` used everywhere
//! in `ringpack` is `theta = phi - phi_0`**, so `theta = 0` is always the geometric TDC
//! (piston position minimal). The bottom dead centre is at `theta = pi + phi_0' - phi_0`
//! with `phi_0' = asin(e / (l - r))`, i.e. exactly `pi` only without offset, and the piston
//! travel is `sqrt((l + r)^2 - e^2) - sqrt((l - r)^2 - e^2)`, which exceeds `2 r` slightly
//! when `e != 0`.
//!
//! Outputs follow the crate conventions: position in metres from TDC, positive towards
//! the crankshaft; velocity and acceleration positive towards the cylinder head. The
//! derivatives are analytic for a constant crank speed `omega`.

use serde::{Deserialize, Serialize};

use super::{EngineError, FieldError};

/// Piston kinematic state at one crank angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PistonState {
    /// Piston (pin) position, m, measured from TDC, positive towards the crankshaft
    /// (0 at TDC, the piston travel at BDC).
    pub position_m: f64,
    /// Piston velocity, m/s, positive towards the cylinder head.
    pub velocity_m_per_s: f64,
    /// Piston acceleration, m/s², positive towards the cylinder head (negative at TDC).
    pub acceleration_m_per_s2: f64,
}

/// Offset slider-crank geometry (config block `engine`, without the speed).
///
/// The crank radius is `stroke_m / 2`. See the [module docs](self) for the crank-angle
/// origin with a pin offset.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SliderCrank {
    /// Cylinder bore diameter, m.
    pub bore_m: f64,
    /// Stroke, m: twice the crank radius (the crank throw). With a pin offset the actual
    /// piston travel is slightly larger, see [`SliderCrank::piston_travel_m`].
    pub stroke_m: f64,
    /// Connecting-rod length (centre of big end to centre of small end), m.
    pub rod_length_m: f64,
    /// Piston-pin offset from the cylinder axis through the crankshaft axis, m; positive
    /// towards the side the crank pin is on during the down strokes (crank angle 0 to
    /// 180 deg). 0 for a centred pin.
    pub pin_offset_m: f64,
}

impl SliderCrank {
    /// Crank radius `r = stroke_m / 2`, m.
    pub fn crank_radius_m(&self) -> f64 {
        0.5 * self.stroke_m
    }

    /// Piston crown (bore) area `pi bore^2 / 4`, m².
    pub fn piston_area_m2(&self) -> f64 {
        0.25 * std::f64::consts::PI * self.bore_m * self.bore_m
    }

    /// Geometric angle of TDC `phi_0 = asin(e / (l + r))`, rad, between the cylinder axis
    /// and the crank at TDC; the crank angle is measured from here.
    pub fn tdc_offset_angle_rad(&self) -> f64 {
        (self.pin_offset_m / (self.rod_length_m + self.crank_radius_m())).asin()
    }

    /// Crank angle of BDC (maximal position), rad, in `(0, 2 pi)`; `pi` without offset.
    pub fn bdc_crank_angle_rad(&self) -> f64 {
        let r = self.crank_radius_m();
        let e = self.pin_offset_m;
        let phi_bdc = std::f64::consts::PI + (e / (self.rod_length_m - r)).asin();
        phi_bdc - self.tdc_offset_angle_rad()
    }

    /// Piston travel between TDC and BDC, m:
    /// `sqrt((l + r)^2 - e^2) - sqrt((l - r)^2 - e^2)` (= stroke without offset).
    pub fn piston_travel_m(&self) -> f64 {
        let r = self.crank_radius_m();
        let l = self.rod_length_m;
        let e = self.pin_offset_m;
        ((l + r).powi(2) - e * e).sqrt() - ((l - r).powi(2) - e * e).sqrt()
    }

    /// Checks that the geometry is usable (all finite, positive bore and stroke,
    /// `rod_length_m > stroke_m / 2 + |pin_offset_m|`). The range limits of
    /// [`SliderCrank::check`] are stricter; this is the physical minimum.
    pub fn validate(&self) -> Result<(), EngineError> {
        let r = self.crank_radius_m();
        let ok = self.bore_m.is_finite()
            && self.bore_m > 0.0
            && self.stroke_m.is_finite()
            && self.stroke_m > 0.0
            && self.pin_offset_m.is_finite()
            && self.rod_length_m.is_finite()
            && self.rod_length_m > r + self.pin_offset_m.abs();
        if ok {
            Ok(())
        } else {
            Err(EngineError::InvalidGeometry {
                bore_m: self.bore_m,
                stroke_m: self.stroke_m,
                rod_length_m: self.rod_length_m,
                pin_offset_m: self.pin_offset_m,
            })
        }
    }

    /// Pushes a [`FieldError`] for every out-of-range field, with paths `"{path}.bore_m"`
    /// etc. Ranges: bore in (0.01, 1] m, stroke in (0.01, 2] m, |pin offset| < bore / 2,
    /// rod length in (stroke / 2 + |pin offset|, 10] m.
    pub fn check(&self, path: &str, errs: &mut Vec<FieldError>) {
        check_geometry(
            path,
            self.bore_m,
            self.stroke_m,
            self.rod_length_m,
            self.pin_offset_m,
            errs,
        );
    }

    /// Piston pin height `y`, `dy/dphi`, `d2y/dphi2` at geometric angle `phi`.
    fn height_and_derivatives(&self, phi: f64) -> (f64, f64, f64) {
        let r = self.crank_radius_m();
        let l = self.rod_length_m;
        let (s, c) = phi.sin_cos();
        let u = self.pin_offset_m - r * s;
        let du = -r * c;
        let ddu = r * s;
        let root = (l * l - u * u).sqrt();
        let y = r * c + root;
        let dy = -r * s - u * du / root;
        let ddy = -r * c - (du * du + u * ddu) / root - u * u * du * du / (root * root * root);
        (y, dy, ddy)
    }

    /// Piston state at crank angle `crank_angle_rad` (0 = TDC, any real value; the
    /// kinematics repeat every 2 pi) for a constant crank speed `omega_rad_per_s`.
    ///
    /// Exact slider-crank relations with analytic derivatives. Returns NaN fields if the
    /// geometry fails [`SliderCrank::validate`]; never panics.
    pub fn piston(&self, crank_angle_rad: f64, omega_rad_per_s: f64) -> PistonState {
        let r = self.crank_radius_m();
        let y_tdc = ((self.rod_length_m + r).powi(2) - self.pin_offset_m.powi(2)).sqrt();
        let phi = crank_angle_rad + self.tdc_offset_angle_rad();
        let (y, dy, ddy) = self.height_and_derivatives(phi);
        PistonState {
            position_m: y_tdc - y,
            velocity_m_per_s: omega_rad_per_s * dy,
            acceleration_m_per_s2: omega_rad_per_s * omega_rad_per_s * ddy,
        }
    }
}

/// Range checks shared by [`SliderCrank::check`] and the `engine` config block.
pub(super) fn check_geometry(
    path: &str,
    bore_m: f64,
    stroke_m: f64,
    rod_length_m: f64,
    pin_offset_m: f64,
    errs: &mut Vec<FieldError>,
) {
    use super::{check_range_open_closed, join};
    check_range_open_closed(errs, &join(path, "bore_m"), bore_m, 0.01, 1.0, "m");
    check_range_open_closed(errs, &join(path, "stroke_m"), stroke_m, 0.01, 2.0, "m");
    let half_bore = 0.5 * bore_m;
    let offset_ok = pin_offset_m.abs() < half_bore; // false for NaN
    if !offset_ok {
        errs.push(FieldError {
            path: join(path, "pin_offset_m"),
            message: format!(
                "must satisfy |pin_offset_m| < bore_m / 2 = {half_bore} m, got {pin_offset_m}"
            ),
        });
    }
    let min_rod = 0.5 * stroke_m + pin_offset_m.abs();
    if !(rod_length_m > min_rod && rod_length_m <= 10.0) {
        errs.push(FieldError {
            path: join(path, "rod_length_m"),
            message: format!(
                "must be in (stroke_m / 2 + |pin_offset_m| = {min_rod}, 10] m, got {rod_length_m}"
            ),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn hd_diesel(pin_offset_m: f64) -> SliderCrank {
        SliderCrank {
            bore_m: 0.137,
            stroke_m: 0.1778,
            rod_length_m: 0.28,
            pin_offset_m,
        }
    }

    const OMEGA: f64 = 1800.0 * 2.0 * PI / 60.0;

    #[test]
    fn tdc_and_bdc_without_offset() {
        let g = hd_diesel(0.0);
        let r = g.crank_radius_m();
        let l = g.rod_length_m;
        let tdc = g.piston(0.0, OMEGA);
        assert!(tdc.position_m.abs() < 1e-14);
        assert!(tdc.velocity_m_per_s.abs() < 1e-12);
        let a_tdc = -r * OMEGA * OMEGA * (1.0 + r / l);
        assert!((tdc.acceleration_m_per_s2 - a_tdc).abs() < 1e-9 * a_tdc.abs());
        let bdc = g.piston(PI, OMEGA);
        assert!((bdc.position_m - g.stroke_m).abs() < 1e-14);
        assert!(bdc.velocity_m_per_s.abs() < 1e-12);
        let a_bdc = r * OMEGA * OMEGA * (1.0 - r / l);
        assert!((bdc.acceleration_m_per_s2 - a_bdc).abs() < 1e-9 * a_bdc.abs());
        // Firing TDC and the next cycle are the same kinematic point.
        let ftdc = g.piston(2.0 * PI, OMEGA);
        assert!(ftdc.position_m.abs() < 1e-14);
        assert!((g.bdc_crank_angle_rad() - PI).abs() < 1e-15);
        assert!((g.piston_travel_m() - g.stroke_m).abs() < 1e-15);
    }

    #[test]
    fn down_stroke_moves_towards_crank() {
        let g = hd_diesel(0.0);
        let s = g.piston(0.5 * PI, OMEGA);
        assert!(s.position_m > 0.0);
        assert!(s.velocity_m_per_s < 0.0, "moving away from the head");
        let s = g.piston(1.5 * PI, OMEGA);
        assert!(s.velocity_m_per_s > 0.0, "moving towards the head");
    }

    #[test]
    fn offset_tdc_is_minimum_and_bdc_is_travel() {
        for e in [0.002, -0.003] {
            let g = hd_diesel(e);
            let tdc = g.piston(0.0, OMEGA);
            assert!(tdc.position_m.abs() < 1e-14);
            assert!(tdc.velocity_m_per_s.abs() < 1e-11);
            for d in [-1e-3, 1e-3] {
                assert!(g.piston(d, OMEGA).position_m > 0.0);
            }
            let th = g.bdc_crank_angle_rad();
            assert!((th - PI).abs() > 1e-4);
            let bdc = g.piston(th, OMEGA);
            assert!((bdc.position_m - g.piston_travel_m()).abs() < 1e-14);
            assert!(bdc.velocity_m_per_s.abs() < 1e-11);
            assert!(g.piston_travel_m() > g.stroke_m);
            for d in [-1e-3, 1e-3] {
                assert!(g.piston(th + d, OMEGA).position_m < g.piston_travel_m());
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for e in [0.0, 0.0025, -0.004] {
            let g = hd_diesel(e);
            for deg in [0.0, 17.0, 90.0, 163.0, 180.0, 250.0, 359.0, 421.0] {
                let th = deg * PI / 180.0;
                let h = 1e-5;
                let t_step = h / OMEGA;
                let p = g.piston(th, OMEGA);
                let pp = g.piston(th + h, OMEGA);
                let pm = g.piston(th - h, OMEGA);
                // Velocity towards the head = -d(position)/dt.
                let v_fd = -(pp.position_m - pm.position_m) / (2.0 * t_step);
                let a_fd = (pp.velocity_m_per_s - pm.velocity_m_per_s) / (2.0 * t_step);
                let v_scale = g.crank_radius_m() * OMEGA;
                let a_scale = v_scale * OMEGA;
                assert!(
                    (p.velocity_m_per_s - v_fd).abs() < 1e-7 * v_scale,
                    "v at {deg} deg, e = {e}: {} vs {v_fd}",
                    p.velocity_m_per_s
                );
                assert!(
                    (p.acceleration_m_per_s2 - a_fd).abs() < 1e-7 * a_scale,
                    "a at {deg} deg, e = {e}: {} vs {a_fd}",
                    p.acceleration_m_per_s2
                );
            }
        }
    }

    #[test]
    fn validate_and_check_reject_bad_geometry() {
        let mut g = hd_diesel(0.0);
        assert!(g.validate().is_ok());
        g.rod_length_m = 0.05;
        assert!(matches!(
            g.validate(),
            Err(EngineError::InvalidGeometry { rod_length_m, .. }) if rod_length_m == 0.05
        ));
        let mut errs = Vec::new();
        g.check("engine", &mut errs);
        assert_eq!(errs.len(), 1);
        assert_eq!(errs[0].path, "engine.rod_length_m");
        assert!(errs[0].message.contains("0.05"), "{}", errs[0].message);
        let bad = SliderCrank {
            bore_m: -0.1,
            stroke_m: f64::NAN,
            rod_length_m: 0.28,
            pin_offset_m: 0.0,
        };
        let mut errs = Vec::new();
        bad.check("engine", &mut errs);
        let paths: Vec<&str> = errs.iter().map(|e| e.path.as_str()).collect();
        assert!(paths.contains(&"engine.bore_m"), "{paths:?}");
        assert!(paths.contains(&"engine.stroke_m"), "{paths:?}");
        assert!(errs[0].message.contains("-0.1"), "{}", errs[0].message);
    }
}
