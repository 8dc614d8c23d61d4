//! Forces and moments on one ring (thesis eqs. 2.1, 2.2, 2.14-2.16, 2.20e-f, 2.24-2.32),
//! per unit circumference, every term separately.
//!
//! Sign conventions: axial forces positive towards the crown; moments positive when they
//! raise the OD edge (the direction of positive twist), about the ring's centroid.
//!
//! Terms:
//! - flank mixture pressure: `+sum p_l dx` (lower flank pushes up), `-sum p_u dx`, and
//!   the moments `sum x p dx` (eqs. 2.29-2.32);
//! - asperity contact per cell `p_asp = K_c (4 - h/sigma)^z` for `h < 4 sigma` (eqs.
//!   2.15-2.16 evaluated per control volume, with the raw clearance);
//! - corner forces: the part of each ring flank outside the groove (from the land edge to
//!   the ring OD) sees the land pressure above / below;
//! - friction (closure): `F_f = -mu N tanh(v_piston / v_s)`, `N` the radial wall load
//!   (ring tension plus groove pressure on the ID minus land pressures on the OD face,
//!   floored at 0), acting at the OD (`M_f = (b/2) F_f`);
//! - inertia `-m' a_piston` in the piston frame (no moment: it acts at the centroid);
//! - running-face moment (closure): the OD face above the contact point at `y_c` sees the
//!   land above, below it the land below, and the wall reaction `N` acts at `y_c`:
//!   `M_face = (p_a - p_b)(H^2/4 - y_c^2)/2 + y_c N`;
//! - torsional resistance `-T (alpha - alpha_0)` with `T` from eq. 2.24.

use super::geometry::RingGeometry;
use super::params::ContactParams;

/// Asperity contact pressure and its derivative with respect to the clearance.
pub fn asperity_pressure(contact: &ContactParams, h: f64) -> (f64, f64) {
    let s = contact.roughness_m;
    // out of contact, without the division: h >= 4 s gives h / s >= 4 (for s > 0, which
    // the configuration checks: 4 s is exact and the rounded quotient monotonic), so this
    // returns exactly where the test on g below would; a NaN h passes on as before
    if h >= 4.0 * s {
        return (0.0, 0.0);
    }
    let g = 4.0 - h / s;
    if g <= 0.0 {
        return (0.0, 0.0);
    }
    let z = contact.asperity_exponent;
    let p = contact.asperity_coefficient_pa * g.powf(z);
    (p, -z * p / (g * s))
}

/// Every force (N/m) and moment (N m/m) term on a ring.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RingLoads {
    /// Mixture pressure on the upper flank (pushes down: <= 0), N/m.
    pub force_gas_upper: f64,
    /// Mixture pressure on the lower flank, N/m.
    pub force_gas_lower: f64,
    /// Asperity contact on the upper flank (<= 0), N/m.
    pub force_asperity_upper: f64,
    /// Asperity contact on the lower flank (>= 0), N/m.
    pub force_asperity_lower: f64,
    /// Land pressure above on the exposed upper corner, N/m.
    pub force_corner_upper: f64,
    /// Land pressure below on the exposed lower corner, N/m.
    pub force_corner_lower: f64,
    /// Ring/liner friction, N/m.
    pub force_friction: f64,
    /// Inertia in the piston frame, N/m.
    pub force_inertia: f64,
    /// Moment of the upper flank pressure, N m/m.
    pub moment_gas_upper: f64,
    /// Moment of the lower flank pressure, N m/m.
    pub moment_gas_lower: f64,
    /// Moment of the upper asperity contact, N m/m.
    pub moment_asperity_upper: f64,
    /// Moment of the lower asperity contact, N m/m.
    pub moment_asperity_lower: f64,
    /// Moment of both corner forces, N m/m.
    pub moment_corner: f64,
    /// Moment of friction, N m/m.
    pub moment_friction: f64,
    /// Running-face moment, N m/m.
    pub moment_face: f64,
    /// Torsional resistance, N m/m.
    pub moment_torsion: f64,
    /// Radial wall load, N/m.
    pub wall_load: f64,
}

impl RingLoads {
    /// Sum of all forces, N/m.
    pub fn force_total(&self) -> f64 {
        self.force_gas_upper
            + self.force_gas_lower
            + self.force_asperity_upper
            + self.force_asperity_lower
            + self.force_corner_upper
            + self.force_corner_lower
            + self.force_friction
            + self.force_inertia
    }

    /// Sum of all moments, N m/m.
    pub fn moment_total(&self) -> f64 {
        self.moment_gas_upper
            + self.moment_gas_lower
            + self.moment_asperity_upper
            + self.moment_asperity_lower
            + self.moment_corner
            + self.moment_friction
            + self.moment_face
            + self.moment_torsion
    }
}

/// Partials of the total force `F` and moment `M` with respect to the ring's own lift and
/// twist and to the three region pressures around it (above, groove, below). Flank cell
/// pressures enter linearly: `dF/dp_j = +-dx`, `dM/dp_j = +-x_j dx`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LoadPartials {
    /// dF/dz, dF/dalpha.
    pub f_lift: f64,
    /// dF/dalpha.
    pub f_twist: f64,
    /// dM/dz.
    pub m_lift: f64,
    /// dM/dalpha.
    pub m_twist: f64,
    /// dF/d(p_above, p_groove, p_below).
    pub f_regions: [f64; 3],
    /// dM/d(p_above, p_groove, p_below).
    pub m_regions: [f64; 3],
}

/// What the loads depend on besides the flank pressures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingInputs<'a> {
    /// Lift, m.
    pub lift_m: f64,
    /// Twist, rad.
    pub twist_rad: f64,
    /// Land pressure above, Pa.
    pub p_above: f64,
    /// Groove-back pressure, Pa.
    pub p_groove: f64,
    /// Land pressure below, Pa.
    pub p_below: f64,
    /// Piston velocity, m/s (towards the head).
    pub piston_velocity_m_per_s: f64,
    /// Piston acceleration, m/s^2 (towards the head).
    pub piston_acceleration_m_per_s2: f64,
    /// Upper flank cell pressures, Pa.
    pub p_upper: &'a [f64],
    /// Lower flank cell pressures, Pa.
    pub p_lower: &'a [f64],
    /// Raw clearances of the upper flank's cells, m (`FlankGeometry::clearance` at this
    /// lift and twist, as the flank evaluation has them; may be below the floor).
    pub h_upper: &'a [f64],
    /// Raw clearances of the lower flank's cells, m.
    pub h_lower: &'a [f64],
    /// Distance between consecutive cell pressures in `p_upper` / `p_lower` (2 when they
    /// are read straight out of the interleaved state vector).
    pub stride: usize,
}

/// Evaluate every load term and the partials of the totals.
pub fn ring_loads(
    g: &RingGeometry,
    contact: &ContactParams,
    inp: &RingInputs,
) -> (RingLoads, LoadPartials) {
    let mut l = RingLoads::default();
    let mut d = LoadPartials::default();
    // flank mixture pressures, both flanks in one loop: four independent sums side by
    // side (each a chain of dependent additions), each in its cells' order
    let (up, lo) = (&g.upper, &g.lower);
    debug_assert_eq!(
        up.cells(),
        lo.cells(),
        "a ring's flanks have one cell count"
    );
    let s = inp.stride;
    let cells = up.x_m.iter().zip(&lo.x_m).zip(up.dx_m.iter().zip(&lo.dx_m));
    for (j, ((&xu, &xl), (&dxu, &dxl))) in cells.enumerate() {
        let (pu, pl) = (inp.p_upper[j * s], inp.p_lower[j * s]);
        l.force_gas_upper -= pu * dxu;
        l.moment_gas_upper -= xu * pu * dxu;
        l.force_gas_lower += pl * dxl;
        l.moment_gas_lower += xl * pl * dxl;
    }
    // asperity contact, per cell with the raw clearance
    for (flank, sgn, hs) in [(up, -1.0, inp.h_upper), (lo, 1.0, inp.h_lower)] {
        let (mut f, mut m) = (0.0, 0.0);
        for ((&x, &h), &dx) in flank.x_m.iter().zip(hs).zip(&flank.dx_m) {
            let (p, dp) = asperity_pressure(contact, h);
            if p == 0.0 && dp == 0.0 {
                // out of contact: nothing to add (most cells)
                continue;
            }
            f += sgn * p * dx;
            m += sgn * x * p * dx;
            // dh/dz = flank.sign, dh/dalpha = flank.sign * x
            let df = sgn * dp * dx * flank.sign;
            d.f_lift += df;
            d.f_twist += df * x;
            d.m_lift += df * x;
            d.m_twist += df * x * x;
        }
        if sgn < 0.0 {
            l.force_asperity_upper = f;
            l.moment_asperity_upper = m;
        } else {
            l.force_asperity_lower = f;
            l.moment_asperity_lower = m;
        }
    }
    // corners: exposed flank outside the groove, centroid of that strip
    let half = 0.5 * g.width_m;
    let xc_u = 0.5 * (up.x_od_m + half);
    let xc_l = 0.5 * (lo.x_od_m + half);
    l.force_corner_upper = -inp.p_above * g.corner_upper_m;
    l.force_corner_lower = inp.p_below * g.corner_lower_m;
    l.moment_corner = l.force_corner_upper * xc_u + l.force_corner_lower * xc_l;
    d.f_regions[0] -= g.corner_upper_m;
    d.f_regions[2] += g.corner_lower_m;
    d.m_regions[0] -= g.corner_upper_m * xc_u;
    d.m_regions[2] += g.corner_lower_m * xc_l;
    // wall load and friction
    let hh = g.height_m;
    let yc = g.face_contact_offset_m;
    let above_len = 0.5 * hh - yc;
    let below_len = 0.5 * hh + yc;
    let n_raw = g.tension_load_n_per_m + inp.p_groove * hh
        - inp.p_above * above_len
        - inp.p_below * below_len;
    let (wall, dwall) = if n_raw > 0.0 {
        (n_raw, [-above_len, hh, -below_len])
    } else {
        (0.0, [0.0; 3])
    };
    l.wall_load = wall;
    let sgn_v = (inp.piston_velocity_m_per_s / g.friction_velocity_scale_m_per_s).tanh();
    let mu = g.friction_coefficient;
    l.force_friction = -mu * wall * sgn_v;
    l.moment_friction = half * l.force_friction;
    for k in 0..3 {
        let dff = -mu * sgn_v * dwall[k];
        d.f_regions[k] += dff;
        d.m_regions[k] += half * dff;
    }
    // inertia
    l.force_inertia = -g.mass_per_length_kg_per_m * inp.piston_acceleration_m_per_s2;
    // running face
    let arm = 0.5 * (0.25 * hh * hh - yc * yc);
    l.moment_face = (inp.p_above - inp.p_below) * arm + yc * wall;
    d.m_regions[0] += arm + yc * dwall[0];
    d.m_regions[1] += yc * dwall[1];
    d.m_regions[2] += -arm + yc * dwall[2];
    // torsion
    l.moment_torsion = -g.torsional_stiffness_n_per_rad * (inp.twist_rad - g.static_twist_rad);
    d.m_twist -= g.torsional_stiffness_n_per_rad;
    (l, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asperity_pressure_vanishes_at_four_sigma_and_fits_hu() {
        let c = ContactParams {
            roughness_m: 0.5e-6,
            asperity_coefficient_pa: 1000.0,
            asperity_exponent: 6.804,
            min_clearance_m: 1e-8,
        };
        assert_eq!(asperity_pressure(&c, 2.0e-6).0, 0.0);
        let (p, dp) = asperity_pressure(&c, 0.5e-6);
        assert!((p - 1000.0 * 3.0f64.powf(6.804)).abs() < 1e-6 * p);
        let e = 1e-12;
        let fd =
            (asperity_pressure(&c, 0.5e-6 + e).0 - asperity_pressure(&c, 0.5e-6 - e).0) / (2.0 * e);
        assert!((fd - dp).abs() < 1e-6 * dp.abs());
    }
}
