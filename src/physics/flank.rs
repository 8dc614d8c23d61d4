//! The two-phase flank channel (thesis eqs. 2.10, 2.13, discretised as 2.25-2.28, with
//! the boundary reservoirs of eqs. 2.33-2.36).
//!
//! Per control volume `j` of width `dx` (backward Euler in time, `^n` the previous step):
//!
//! - oil:  `dx (phi h - phi^n h^n) + dt (F_{j+1/2} - F_{j-1/2}) = 0`, with the volume flux
//!   `F = phi_c(phi_up) h_f^3 (p_L - p_R) / (12 mu_oil d)` and `phi_c = phi^2 (3 - phi)/2`;
//! - gas: `dx ((1-phi) h p - ((1-phi) h p)^n) / (R T) + dt (G_{j+1/2} - G_{j-1/2}) = 0`, with
//!   the mass flux `G = (1-phi_up)^3 h_f^3 (p_L^2 - p_R^2) / (24 mu_gas R T d)`.
//!
//! `phi_up` is the oil fraction of the upstream cell (the one with the higher pressure;
//! smoothed over a few pascals of pressure difference, see [`UPWIND_BAND_PA`]),
//! `h_f` the mean clearance of the two cells and `d` the distance between the two
//! pressure points. Squeeze is carried by the time derivative of `h`.
//!
//! Deviation from the thesis, on purpose: the thesis upwinds the gas pressure factor
//! (`p_1^t` in eq. 2.26); here it is the face mean `(p_L + p_R)/2`, which makes the gas flux
//! exactly `h^3 (p_L^2 - p_R^2)/(24 mu R T d)` (second order, and exact compressible
//! Poiseuille flow through a uniform channel). Boundedness of `phi` needs only the oil
//! fraction upwinded, which it is.
//!
//! Boundaries: the pressure point of the adjacent region sits at the flank end, half a
//! cell from the end cell's centre (`d = dx/2`); the ghost's oil fraction is
//! `min(1, h_res / h_end)` (eqs. 2.33-2.36), and its clearance is the end cell's.

use super::geometry::FlankGeometry;

/// Oil conductance factor `phi_c = phi^2 (3 - phi) / 2` and its derivative (eq. 2.10),
/// extended by 0 below `phi = 0` (C1) and by the same cubic just above 1 (where Newton
/// iterates may pass, see [`PHI_SLACK`]).
pub fn oil_conductance(phi: f64) -> (f64, f64) {
    let p = phi.clamp(0.0, 1.0 + PHI_SLACK);
    (0.5 * p * p * (3.0 - p), 1.5 * p * (2.0 - p))
}

/// Gas conductance factor `(1 - phi)^3` and its derivative (eq. 2.13), extended by 0
/// above `phi = 1` (C2) and by the same cubic just below 0.
pub fn gas_conductance(phi: f64) -> (f64, f64) {
    let q = (1.0 - phi.clamp(-PHI_SLACK, 1.0)).max(0.0);
    (q * q * q, -3.0 * q * q)
}

/// How far outside [0, 1] a Newton iterate's oil fraction may go (projection box
/// `[-PHI_SLACK, 1 + PHI_SLACK]`).
///
/// Deviation from MODEL.md's "keep phi in [0, 1] inside the iteration", on purpose: a
/// cell filling up needs its pressure to rise, but at `phi = 1` the gas equation has no
/// pressure derivative (`d/dp (1 - phi) h p = 0`), so a projection onto `phi <= 1` stalls
/// Newton with the oil and gas residuals of that cell stuck at opposite values (seen on
/// the HD baseline just after peak pressure). Converged states still satisfy
/// `0 <= phi <= 1` to the tolerance, by the structure of the equations: gas can only
/// enter a cell with `phi >= 1` (its outflow conductance is 0), so its gas content
/// `(1 - phi) h p` stays non-negative; likewise oil cannot leave a cell with `phi <= 0`
/// (see [`UPWIND_BAND_PA`]). Outputs clamp to [0, 1].
pub const PHI_SLACK: f64 = 0.05;

/// Smooth floor (closure for the clearance, see [`crate::physics::params::ContactParams`],
/// and for the groove gas volume): `h` above `2 h_min`, `h_min + h^2/(4 h_min)` between 0
/// and `2 h_min`, `h_min` below 0. Returns the floored value and its derivative; C1.
pub fn smooth_floor(h: f64, h_min: f64) -> (f64, f64) {
    if h >= 2.0 * h_min {
        (h, 1.0)
    } else if h > 0.0 {
        (h_min + h * h / (4.0 * h_min), h / (2.0 * h_min))
    } else {
        (h_min, 0.0)
    }
}

/// Fluxes through one face and their partials with respect to the face's left and right
/// pressure and oil fraction and to the floored clearances of the adjacent real cells.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Face {
    /// Oil volume flux towards +x (the OD), m^2/s per unit circumference.
    pub oil: f64,
    /// Gas mass flux towards +x, kg/(m s) per unit circumference.
    pub gas: f64,
    /// Partials of `oil`: [p_left, phi_left, p_right, phi_right, h_left, h_right].
    pub d_oil: [f64; 6],
    /// Partials of `gas`, same order.
    pub d_gas: [f64; 6],
}

/// Index names into [`Face::d_oil`] / [`Face::d_gas`].
pub mod slot {
    /// Left pressure.
    pub const PL: usize = 0;
    /// Left oil fraction.
    pub const FL: usize = 1;
    /// Right pressure.
    pub const PR: usize = 2;
    /// Right oil fraction.
    pub const FR: usize = 3;
    /// Clearance of the left real cell.
    pub const HL: usize = 4;
    /// Clearance of the right real cell.
    pub const HR: usize = 5;
}

/// Transport coefficients of one flank.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlankFluids {
    /// Oil viscosity, Pa s.
    pub oil_viscosity_pa_s: f64,
    /// Gas viscosity, Pa s.
    pub gas_viscosity_pa_s: f64,
    /// `R T` of the gas in the clearance, J/kg.
    pub rt_j_per_kg: f64,
}

/// Half-width of the pressure-difference band in which the upwind switch is smoothed, Pa
/// (closure).
///
/// The flux through a face is `K(phi_L) s(dp) - K(phi_R) s(-dp)` (times the face's
/// geometric factor), with `s` a smooth positive part: `s(x) = x` for `x >= d`, `0` for
/// `x <= -d`, `(x + d)^2 / (4 d)` between, so that `s(x) - s(-x) = x` exactly. Outside the
/// band this is plain upwinding; inside it is C1, so Newton does not stall where two
/// cells' pressures cross. Each cell's outflow is proportional to its own conductance, so
/// an empty cell (no oil, or no gas) cannot lose what it does not have: the oil fraction
/// stays in [0, 1]. With equal conductances the flux is exactly `K dp`. The price is a
/// flux of at most `|K_L - K_R| d / 4` at zero pressure difference.
pub const UPWIND_BAND_PA: f64 = 2.0;

/// The smooth positive part `s(x)` of [`UPWIND_BAND_PA`] and its derivative.
fn smooth_positive(x: f64) -> (f64, f64) {
    let d = UPWIND_BAND_PA;
    if x >= d {
        (x, 1.0)
    } else if x <= -d {
        (0.0, 0.0)
    } else {
        ((x + d) * (x + d) / (4.0 * d), (x + d) / (2.0 * d))
    }
}

/// Flux through a face between pressure points `d` apart, with `h_f` its clearance and
/// `dh_l`, `dh_r` the derivatives of `h_f` with respect to the left / right cell clearance.
#[allow(clippy::too_many_arguments)]
fn face_flux(
    fluids: &FlankFluids,
    d: f64,
    pl: f64,
    phil: f64,
    pr: f64,
    phir: f64,
    h_f: f64,
    dh_l: f64,
    dh_r: f64,
) -> Face {
    let dp = pl - pr;
    let (sp, dsp) = smooth_positive(dp);
    let (sn, dsn) = smooth_positive(-dp);
    let (kol, dkol) = oil_conductance(phil);
    let (kor, dkor) = oil_conductance(phir);
    let (kgl, dkgl) = gas_conductance(phil);
    let (kgr, dkgr) = gas_conductance(phir);
    // upwinded "conductance times pressure difference" and its d/d(dp)
    let ao = kol * sp - kor * sn;
    let dao = kol * dsp + kor * dsn;
    let ag = kgl * sp - kgr * sn;
    let dag = kgl * dsp + kgr * dsn;
    let h3 = h_f * h_f * h_f;
    let co = h3 / (12.0 * fluids.oil_viscosity_pa_s * d);
    let cg = h3 / (24.0 * fluids.gas_viscosity_pa_s * fluids.rt_j_per_kg * d);
    let sum = pl + pr;
    let oil = co * ao;
    let gas = cg * ag * sum;
    let doil_dh = 3.0 * oil / h_f;
    let dgas_dh = 3.0 * gas / h_f;
    let d_oil = [
        co * dao,
        co * dkol * sp,
        -co * dao,
        -co * dkor * sn,
        doil_dh * dh_l,
        doil_dh * dh_r,
    ];
    let d_gas = [
        cg * (dag * sum + ag),
        cg * dkgl * sp * sum,
        cg * (-dag * sum + ag),
        -cg * dkgr * sn * sum,
        dgas_dh * dh_l,
        dgas_dh * dh_r,
    ];
    Face {
        oil,
        gas,
        d_oil,
        d_gas,
    }
}

/// The state of one flank read out of the unknown vector, with clearances and fluxes:
/// shared by the residual assembly and by the outputs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FlankEval {
    /// Raw clearance at each cell, m (may be below the floor).
    pub h_raw: Vec<f64>,
    /// Floored clearance at each cell, m.
    pub h: Vec<f64>,
    /// d(floored)/d(raw) at each cell.
    pub dh: Vec<f64>,
    /// Faces 0..=N: face 0 at the ID end, face N at the OD end.
    pub faces: Vec<Face>,
    /// d(face 0 ghost oil fraction)/d(h_0) and d(face N ghost)/d(h_{N-1}) are folded into
    /// the faces' clearance partials; these are the ghost oil fractions themselves.
    pub ghost_phi: [f64; 2],
}

/// Inputs of a flank evaluation besides the cell unknowns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlankBoundary {
    /// Pressure of the region at the ID end (the groove back), Pa.
    pub p_id: f64,
    /// Pressure of the region at the OD end (land above or below), Pa.
    pub p_od: f64,
    /// Reservoir oil height at the ID end, m.
    pub reservoir_id_m: f64,
    /// Reservoir oil height at the OD end, m.
    pub reservoir_od_m: f64,
}

impl FlankEval {
    /// Evaluate clearances and fluxes. `p` and `phi` are read through `cell(j) -> (p, phi)`.
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        &mut self,
        geom: &FlankGeometry,
        fluids: &FlankFluids,
        h_min: f64,
        lift_m: f64,
        twist_rad: f64,
        bc: &FlankBoundary,
        cell: impl Fn(usize) -> (f64, f64),
    ) {
        let n = geom.cells();
        self.h_raw.resize(n, 0.0);
        self.h.resize(n, 0.0);
        self.dh.resize(n, 0.0);
        self.faces.resize(n + 1, Face::default());
        for j in 0..n {
            let raw = geom.clearance(j, lift_m, twist_rad);
            let (h, dh) = smooth_floor(raw, h_min);
            self.h_raw[j] = raw;
            self.h[j] = h;
            self.dh[j] = dh;
        }
        let dx = geom.dx_m;
        for k in 1..n {
            let (pl, fl) = cell(k - 1);
            let (pr, fr) = cell(k);
            let hf = 0.5 * (self.h[k - 1] + self.h[k]);
            self.faces[k] = face_flux(fluids, dx, pl, fl, pr, fr, hf, 0.5, 0.5);
        }
        // ID end: ghost on the left.
        let (p0, f0) = cell(0);
        let h0 = self.h[0];
        let (g0, dg0) = ghost_phi(bc.reservoir_id_m, h0);
        let mut face = face_flux(fluids, 0.5 * dx, bc.p_id, g0, p0, f0, h0, 0.0, 1.0);
        face.d_oil[slot::HR] += face.d_oil[slot::FL] * dg0;
        face.d_gas[slot::HR] += face.d_gas[slot::FL] * dg0;
        face.d_oil[slot::FL] = 0.0;
        face.d_gas[slot::FL] = 0.0;
        self.faces[0] = face;
        // OD end: ghost on the right.
        let (pn, fnn) = cell(n - 1);
        let hn = self.h[n - 1];
        let (gn, dgn) = ghost_phi(bc.reservoir_od_m, hn);
        let mut face = face_flux(fluids, 0.5 * dx, pn, fnn, bc.p_od, gn, hn, 1.0, 0.0);
        face.d_oil[slot::HL] += face.d_oil[slot::FR] * dgn;
        face.d_gas[slot::HL] += face.d_gas[slot::FR] * dgn;
        face.d_oil[slot::FR] = 0.0;
        face.d_gas[slot::FR] = 0.0;
        self.faces[n] = face;
        self.ghost_phi = [g0, gn];
    }
}

/// Ghost-cell oil fraction `min(1, h_res / h)` and its derivative with respect to `h`.
fn ghost_phi(reservoir_m: f64, h: f64) -> (f64, f64) {
    let r = reservoir_m.max(0.0);
    if r >= h {
        (1.0, 0.0)
    } else {
        (r / h, -r / (h * h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conductances_at_the_ends() {
        assert_eq!(oil_conductance(0.0), (0.0, 0.0));
        assert_eq!(oil_conductance(1.0), (1.0, 1.5));
        assert_eq!(gas_conductance(0.0), (1.0, -3.0));
        assert_eq!(gas_conductance(1.0).0, 0.0);
    }

    #[test]
    fn floor_is_c1() {
        let hm = 1e-8;
        let (a, da) = smooth_floor(2.0 * hm, hm);
        let (b, db) = smooth_floor(2.0 * hm - 1e-16, hm);
        assert!((a - b).abs() < 1e-15 && (da - db).abs() < 1e-6);
        assert_eq!(smooth_floor(-1.0, hm), (hm, 0.0));
        assert!((smooth_floor(0.0, hm).0 - hm).abs() < 1e-20);
    }

    #[test]
    fn face_partials_match_finite_differences() {
        let fl = FlankFluids {
            oil_viscosity_pa_s: 0.01,
            gas_viscosity_pa_s: 2e-5,
            rt_j_per_kg: 287.0 * 450.0,
        };
        for &(pl, phil, pr, phir) in &[
            (2e5, 0.3, 1e5, 0.8),
            (1e5, 0.3, 2e5, 0.8),
            (1.5e5, 0.999, 1.4e5, 0.001),
        ] {
            let h = 5e-6;
            let base = face_flux(&fl, 1e-4, pl, phil, pr, phir, h, 0.5, 0.5);
            let vars = [pl, phil, pr, phir, h, h];
            for k in 0..6 {
                let step = if k % 2 == 0 && k < 4 {
                    1.0
                } else if k < 4 {
                    1e-6
                } else {
                    1e-12
                };
                let mut v = vars;
                v[k] += step;
                let hf = |v: &[f64; 6]| 0.5 * (v[4] + v[5]);
                let plus = face_flux(&fl, 1e-4, v[0], v[1], v[2], v[3], hf(&v), 0.5, 0.5);
                v[k] -= 2.0 * step;
                let minus = face_flux(&fl, 1e-4, v[0], v[1], v[2], v[3], hf(&v), 0.5, 0.5);
                let fd_o = (plus.oil - minus.oil) / (2.0 * step);
                let fd_g = (plus.gas - minus.gas) / (2.0 * step);
                assert!(
                    (fd_o - base.d_oil[k]).abs() <= 1e-5 * fd_o.abs() + 1e-20,
                    "oil {k}"
                );
                assert!(
                    (fd_g - base.d_gas[k]).abs() <= 1e-5 * fd_g.abs() + 1e-20,
                    "gas {k}"
                );
            }
        }
    }
}
