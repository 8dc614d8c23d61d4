//! 0-D single-zone cylinder model: cylinder pressure from the first law with Wiebe heat
//! release, Woschni wall heat transfer and compressible valve flow to constant-pressure
//! manifolds, integrated to a periodic cycle and tabulated.
//!
//! # Equations
//!
//! Crank angle `theta` in degrees (0 = TDC at the start of intake, firing TDC 360). The
//! cylinder holds one ideal-gas zone of mass `m`, temperature `T` and fresh-air mass
//! `m_a`, at `p = m R T / V`, `V = V_c + A x(theta)` ([`SliderCrank`],
//! `V_c = A travel / (CR - 1)`), with `c_v(T)` linear in `T` ([`ModelGas`]). Per degree:
//!
//! ```text
//! dm/dtheta    = sum_k mdot_k dt/dtheta
//! m c_v dT/dtheta = dQ_c - dQ_w - p dV + sum_k mdot_k (h_k - u(T)) dt/dtheta
//! dm_a/dtheta  = sum_k mdot_k x_k dt/dtheta - AFR_st dQ_c / (LHV eta_c)
//! ```
//!
//! `k` runs over the intake and exhaust valves; `mdot_k > 0` into the cylinder, with the
//! upstream state's enthalpy `h_k` and air fraction `x_k` (manifold `T` and, for the
//! intake, air; for the exhaust, the mass-averaged air fraction of the previous cycle's
//! exhaust outflow; the cylinder's own when gas leaves). Valve flow is the isentropic
//! orifice (Heywood 1988, eqs. C.8-C.9):
//! `mdot = C_d A p_0 / sqrt(R T_0) Psi(p / p_0)`, subsonic
//! `Psi = sqrt(2 g / (g - 1) (r^(2/g) - r^((g+1)/g)))`, choked below
//! `r* = (2 / (g + 1))^(g/(g-1))`, `g = gamma(T_0)`; within `1 - r <`
//! [`ORIFICE_LINEAR_BAND`] `Psi` is a quadratic in `1 - r` matching value and slope (its
//! slope is infinite at `r = 1`). Heat release `dQ_c = m_f LHV eta_c dx_b` (single or
//! double Wiebe, [`Combustion`]); the fuel's mass is not added to the charge. Wall heat
//! `dQ_w = h_W A_w (T - T_w) dt` with Woschni's `h_W` ([`Woschni`]).
//!
//! # Cycle and table
//!
//! The state starts at the table node at or before the intake valve's zero-lift closing
//! with the intake
//! manifold's pressure and temperature, pure air; each cycle is integrated with RK4 at
//! [`TABLE_STEP_DEG`] / [`RK4_SUBSTEPS`], recording the pressure and `dp/dtheta` at every
//! node, and restarted from its own end state (and the exhaust manifold's new air
//! fraction) until the largest relative change of `m`, `T`, `m_a` and that fraction over
//! a cycle is below [`PERIODIC_TOL`]. The last cycle's nodes are evaluated by periodic
//! cubic Hermite interpolation with the ODE's own slopes. Per cycle, the work `int p dV`,
//! the heat released and lost, and the enthalpy and mass through each valve are integrated
//! with the state (same RK4), so the energy balance
//! `Q_c = W + Q_w - H_in,net + (U_end - U_start)` is checked by [`CylinderReport`].

mod params;
#[cfg(test)]
pub(crate) mod tests;

use std::f64::consts::PI;

use super::kinematics::SliderCrank;
use super::pressure::{periodic_hermite, PressureMode};
use super::{EngineError, FieldError};

use params::{forward_deg, Wiebe};
pub use params::{
    Combustion, CylinderModelParams, Fuel, FuelMetering, ModelGas, ValveSide, Woschni,
};

/// Spacing of the pressure table, deg.
pub const TABLE_STEP_DEG: f64 = 0.1;
/// RK4 steps per table interval.
pub const RK4_SUBSTEPS: usize = 2;
/// The cycle is periodic when no relative change of the state over a cycle exceeds this.
pub const PERIODIC_TOL: f64 = 1e-10;
/// Cycles integrated at most while looking for the periodic state.
pub const MAX_CYCLES: usize = 300;
/// Band `1 - p/p_0` below which the orifice function is the C1 quadratic.
pub const ORIFICE_LINEAR_BAND: f64 = 1e-3;

/// Number of table nodes over one cycle.
const N_TABLE: usize = 7200;

/// Components of the integrated state.
const M: usize = 0; // cylinder mass, kg
const T: usize = 1; // temperature, K
const MA: usize = 2; // fresh-air mass, kg
const W: usize = 3; // work int p dV, J
const QW: usize = 4; // wall heat loss, J
const QC: usize = 5; // heat released, J
const HI: usize = 6; // enthalpy in through the intake (net), J
const HE: usize = 7; // enthalpy in through the exhaust (net), J
const MI_IN: usize = 8; // mass in through the intake, kg
const MI_OUT: usize = 9; // mass out through the intake, kg
const ME_IN: usize = 10; // mass in through the exhaust, kg
const ME_OUT: usize = 11; // mass out through the exhaust, kg
const MA_EOUT: usize = 12; // fresh air out through the exhaust, kg
const NY: usize = 13;

type State = [f64; NY];

/// Isentropic orifice function `Psi(r, g)` (mass flux over `p_0 / sqrt(R T_0)`), with
/// the C1 quadratic within [`ORIFICE_LINEAR_BAND`] of `r = 1`. `r` in `[0, 1]`.
pub fn orifice_psi(r: f64, g: f64) -> f64 {
    let exact = |r: f64| {
        let r_crit = (2.0 / (g + 1.0)).powf(g / (g - 1.0));
        let r = r.max(r_crit);
        (2.0 * g / (g - 1.0) * (r.powf(2.0 / g) - r.powf((g + 1.0) / g)))
            .max(0.0)
            .sqrt()
    };
    let d = 1.0 - r;
    let e = ORIFICE_LINEAR_BAND;
    if d >= e {
        return exact(r);
    }
    if d <= 0.0 {
        return 0.0;
    }
    // Value and slope (in d) at the band edge; q = e Psi'(e) / Psi(e).
    let psi_e = exact(1.0 - e);
    let h = 1e-6 * e;
    let slope_e = (exact(1.0 - e - h) - exact(1.0 - e + h)) / (2.0 * h);
    let q = e * slope_e / psi_e;
    let s = d / e;
    psi_e * ((2.0 - q) * s + (q - 1.0) * s * s)
}

/// Mass flow into the cylinder, kg/s (negative: out), through `area_m2` (C_d included)
/// between the cylinder at `(p, t)` and a manifold at `(p_m, t_m)`.
fn valve_flow(gas: &ModelGas, area_m2: f64, p: f64, t: f64, p_m: f64, t_m: f64) -> f64 {
    if area_m2 <= 0.0 || p == p_m {
        return 0.0;
    }
    let r_gas = gas.gas_constant_j_per_kg_k;
    if p_m > p {
        area_m2 * p_m / (r_gas * t_m).sqrt() * orifice_psi(p / p_m, gas.gamma(t_m))
    } else {
        -area_m2 * p / (r_gas * t).sqrt() * orifice_psi(p_m / p, gas.gamma(t))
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
        let area_m2 = geometry.piston_area_m2();
        Ok(Self {
            geometry: *geometry,
            area_m2,
            clearance_m3: area_m2 * geometry.piston_travel_m() / (compression_ratio - 1.0),
        })
    }

    /// Volume, m³, dV/dtheta, m³/deg, and piston position, m, at `deg`.
    fn at(&self, deg: f64) -> (f64, f64, f64) {
        let s = self.geometry.piston(deg.to_radians(), 1.0);
        (
            self.clearance_m3 + self.area_m2 * s.position_m,
            -self.area_m2 * s.velocity_m_per_s * (PI / 180.0),
            s.position_m,
        )
    }
}

/// What stays fixed during one cycle's integration.
struct CycleInputs {
    /// Total heat release, J.
    q_total_j: f64,
    /// Air fraction of the gas that flows back from the exhaust manifold.
    exhaust_air_fraction: f64,
    /// Woschni reference state at intake-valve closing: p, T, V.
    p_ref: f64,
    t_ref: f64,
    v_ref: f64,
}

/// The model ready to integrate.
struct Model {
    p: CylinderModelParams,
    vol: Volume,
    wiebes: [(f64, Wiebe); 2],
    /// dt/dtheta, s/deg.
    dt_ddeg: f64,
    mean_piston_speed: f64,
    displacement_m3: f64,
    firing: bool,
    /// RK4 steps per table interval.
    substeps: usize,
    /// Zero-lift intake closing and exhaust opening, deg: the closed period.
    ivc_deg: f64,
    evo_deg: f64,
}

/// Instantaneous values the table and the report need besides the state derivative.
struct Rates {
    dy: State,
    pressure_pa: f64,
    dp_ddeg: f64,
}

impl Model {
    fn burn_rate_per_deg(&self, deg: f64) -> f64 {
        self.wiebes
            .iter()
            .map(|(w, f)| {
                if *w > 0.0 {
                    w * f.rate_per_deg(deg)
                } else {
                    0.0
                }
            })
            .sum()
    }

    fn valves_closed(&self, deg: f64) -> bool {
        forward_deg(self.ivc_deg, deg) < forward_deg(self.ivc_deg, self.evo_deg)
    }

    fn rates(&self, deg: f64, y: &State, c: &CycleInputs) -> Rates {
        let gas = &self.p.gas;
        let (v, dv, x) = self.vol.at(deg);
        let (m, t, ma) = (y[M], y[T], y[MA]);
        let r_gas = gas.gas_constant_j_per_kg_k;
        let p = m * r_gas * t / v;
        let u = gas.internal_energy(t);
        let h = u + r_gas * t;
        let x_cyl = (ma / m).clamp(0.0, 1.0);
        let dt = self.dt_ddeg;

        // Wall heat transfer, J/deg.
        let wo = &self.p.woschni;
        let dqw = if wo.coefficient > 0.0 {
            let closed = self.valves_closed(deg);
            let c1 = if closed {
                wo.c1_closed
            } else {
                wo.c1_gas_exchange
            };
            let mut w = c1 * self.mean_piston_speed;
            if closed
                && self.firing
                && forward_deg(self.ivc_deg, deg)
                    >= forward_deg(self.ivc_deg, 360.0 + self.p.combustion.start_deg)
            {
                let g_ref = gas.gamma(c.t_ref);
                let p_mot = c.p_ref * (c.v_ref / v).powf(g_ref);
                w += wo.c2_m_per_s_k * self.displacement_m3 * c.t_ref / (c.p_ref * c.v_ref)
                    * (p - p_mot).max(0.0);
            }
            let bore = self.vol.geometry.bore_m;
            let h_w = wo.coefficient
                * bore.powf(-0.2)
                * (p * 1e-3).powf(0.8)
                * t.powf(-0.55)
                * w.powf(0.8);
            let area =
                2.0 * self.vol.area_m2 + PI * bore * (x + self.vol.clearance_m3 / self.vol.area_m2);
            h_w * area * (t - wo.wall_temperature_k) * dt
        } else {
            0.0
        };

        // Heat release, J/deg.
        let dqc = if self.firing {
            c.q_total_j * self.burn_rate_per_deg(deg)
        } else {
            0.0
        };
        let air_burnt = if self.firing {
            let f = &self.p.fuel;
            f.stoichiometric_air_fuel_ratio * dqc
                / (f.lower_heating_value_j_per_kg * f.combustion_efficiency)
        } else {
            0.0
        };

        // Valves, kg/s into the cylinder.
        let ip = &self.p.intake;
        let ep = &self.p.exhaust;
        let mi = valve_flow(
            gas,
            ip.effective_area_m2(deg),
            p,
            t,
            ip.pressure_pa,
            ip.temperature_k,
        );
        let me = valve_flow(
            gas,
            ep.effective_area_m2(deg),
            p,
            t,
            ep.pressure_pa,
            ep.temperature_k,
        );
        let (hi, xi) = if mi > 0.0 {
            (gas.enthalpy(ip.temperature_k), 1.0)
        } else {
            (h, x_cyl)
        };
        let (he, xe) = if me > 0.0 {
            (gas.enthalpy(ep.temperature_k), c.exhaust_air_fraction)
        } else {
            (h, x_cyl)
        };

        let mut dy = [0.0; NY];
        dy[M] = (mi + me) * dt;
        let cv = gas.cv(t);
        dy[T] = (dqc - dqw - p * dv + (mi * (hi - u) + me * (he - u)) * dt) / (m * cv);
        dy[MA] = (mi * xi + me * xe) * dt - air_burnt;
        dy[W] = p * dv;
        dy[QW] = dqw;
        dy[QC] = dqc;
        dy[HI] = mi * hi * dt;
        dy[HE] = me * he * dt;
        dy[MI_IN] = mi.max(0.0) * dt;
        dy[MI_OUT] = (-mi).max(0.0) * dt;
        dy[ME_IN] = me.max(0.0) * dt;
        dy[ME_OUT] = (-me).max(0.0) * dt;
        dy[MA_EOUT] = (-me).max(0.0) * x_cyl * dt;
        let dp_ddeg = p * (dy[M] / m + dy[T] / t - dv / v);
        Rates {
            dy,
            pressure_pa: p,
            dp_ddeg,
        }
    }

    /// One cycle from table node `k0` with `y0`; returns the end state (accumulators from
    /// 0) and the pressure and slope (Pa per table step) at each node.
    fn cycle(
        &self,
        k0: usize,
        y0: &State,
        c: &CycleInputs,
        table: &mut [f64],
        slopes: &mut [f64],
    ) -> Result<State, EngineError> {
        let mut y = *y0;
        for a in W..NY {
            y[a] = 0.0;
        }
        let h = TABLE_STEP_DEG / self.substeps as f64;
        let add = |y: &State, k: &State, f: f64| -> State {
            let mut out = *y;
            for a in 0..NY {
                out[a] += f * k[a];
            }
            out
        };
        for n in 0..N_TABLE {
            let node = (k0 + n) % N_TABLE;
            let mut deg = (k0 + n) as f64 * TABLE_STEP_DEG;
            let r = self.rates(deg, &y, c);
            if !(r.pressure_pa.is_finite() && y[T] > 0.0 && y[M] > 0.0) {
                return Err(EngineError::CylinderModelDiverged {
                    crank_angle_deg: deg.rem_euclid(720.0),
                    pressure_pa: r.pressure_pa,
                    temperature_k: y[T],
                });
            }
            table[node] = r.pressure_pa;
            slopes[node] = r.dp_ddeg * TABLE_STEP_DEG;
            let mut k1 = r.dy;
            for s in 0..self.substeps {
                if s > 0 {
                    k1 = self.rates(deg, &y, c).dy;
                }
                let k2 = self.rates(deg + 0.5 * h, &add(&y, &k1, 0.5 * h), c).dy;
                let k3 = self.rates(deg + 0.5 * h, &add(&y, &k2, 0.5 * h), c).dy;
                let k4 = self.rates(deg + h, &add(&y, &k3, h), c).dy;
                for a in 0..NY {
                    y[a] += h / 6.0 * (k1[a] + 2.0 * k2[a] + 2.0 * k3[a] + k4[a]);
                }
                deg += h;
            }
        }
        Ok(y)
    }
}

/// Energy and mass flows of the periodic cycle, and the trapped state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderReport {
    /// Cycles integrated until the state was periodic.
    pub cycles_to_periodic: usize,
    /// Largest relative change of the state over the last cycle.
    pub periodic_change: f64,
    /// Crank angle where each cycle starts (the table node at or before the intake's
    /// zero-lift closing), deg.
    pub start_deg: f64,
    /// Trapped mass at the start angle, kg.
    pub trapped_mass_kg: f64,
    /// Trapped fresh air at the start angle, kg.
    pub trapped_air_kg: f64,
    /// Pressure at the start angle, Pa.
    pub trapped_pressure_pa: f64,
    /// Temperature at the start angle, K.
    pub trapped_temperature_k: f64,
    /// Fuel burnt per cycle, kg (0 when motored).
    pub fuel_kg: f64,
    /// Fuel/air equivalence ratio of the trapped fresh air (0 when motored).
    pub equivalence_ratio: f64,
    /// Heat released `m_f LHV eta_c x_b(end)`, J.
    pub heat_released_j: f64,
    /// Indicated work `int p dV` over the cycle, J.
    pub work_j: f64,
    /// Heat lost to the walls, J.
    pub wall_heat_j: f64,
    /// Net enthalpy into the cylinder through the intake valves, J.
    pub intake_enthalpy_in_j: f64,
    /// Net enthalpy into the cylinder through the exhaust valves, J (negative: out).
    pub exhaust_enthalpy_in_j: f64,
    /// Change of the internal energy over the cycle `U_end - U_start`, J.
    pub internal_energy_change_j: f64,
    /// Mass in and out through the intake valves, kg.
    pub intake_mass_in_kg: f64,
    /// Mass back out through the intake valves, kg.
    pub intake_mass_out_kg: f64,
    /// Mass in (backflow) through the exhaust valves, kg.
    pub exhaust_mass_in_kg: f64,
    /// Mass out through the exhaust valves, kg.
    pub exhaust_mass_out_kg: f64,
    /// Air fraction of the gas leaving through the exhaust valves.
    pub exhaust_air_fraction: f64,
}

impl CylinderReport {
    /// `Q_c - W - Q_w + H_in,net - (U_end - U_start)` over the cycle, J: zero up to the
    /// integrator's error.
    pub fn energy_residual_j(&self) -> f64 {
        self.heat_released_j - self.work_j - self.wall_heat_j
            + self.intake_enthalpy_in_j
            + self.exhaust_enthalpy_in_j
            - self.internal_energy_change_j
    }

    /// Net mass into the cylinder over the cycle, kg: zero for the periodic cycle.
    pub fn net_mass_in_kg(&self) -> f64 {
        self.intake_mass_in_kg - self.intake_mass_out_kg + self.exhaust_mass_in_kg
            - self.exhaust_mass_out_kg
    }
}

/// The periodic cycle of the 0-D model, tabulated: see the [module docs](self).
#[derive(Debug, Clone, PartialEq)]
pub struct CylinderCycle {
    params: CylinderModelParams,
    /// Pressure at `i * TABLE_STEP_DEG`, Pa.
    table_pa: Vec<f64>,
    /// dp per table step at the nodes, Pa.
    slope_pa_per_step: Vec<f64>,
    report: CylinderReport,
}

impl CylinderCycle {
    /// Integrates the model for `params` on `geometry` at `speed_rpm` to its periodic cycle.
    ///
    /// Errors: parameters out of range ([`EngineError::InvalidConfig`]), invalid geometry,
    /// more fuel than the trapped air can burn, a diverging integration or no periodic
    /// state within [`MAX_CYCLES`].
    pub fn new(
        params: &CylinderModelParams,
        geometry: &SliderCrank,
        speed_rpm: f64,
    ) -> Result<Self, EngineError> {
        Self::with_substeps(params, geometry, speed_rpm, RK4_SUBSTEPS)
    }

    /// [`CylinderCycle::new`] with `substeps` RK4 steps per table interval.
    fn with_substeps(
        params: &CylinderModelParams,
        geometry: &SliderCrank,
        speed_rpm: f64,
        substeps: usize,
    ) -> Result<Self, EngineError> {
        let mut errs: Vec<FieldError> = Vec::new();
        params.check("model", &mut errs);
        if let Some(e) = errs.into_iter().next() {
            return Err(EngineError::InvalidConfig(e));
        }
        if !(speed_rpm > 0.0 && speed_rpm.is_finite()) {
            return Err(EngineError::InvalidSpeed { speed_rpm });
        }
        let vol = Volume::new(geometry, params.compression_ratio)?;
        let firing = params.mode == PressureMode::Firing;
        let model = Model {
            p: *params,
            vol,
            wiebes: params.combustion.wiebes(),
            dt_ddeg: 1.0 / (6.0 * speed_rpm),
            mean_piston_speed: 2.0 * geometry.stroke_m * speed_rpm / 60.0,
            displacement_m3: vol.area_m2 * geometry.piston_travel_m(),
            firing,
            substeps,
            ivc_deg: params.intake.zero_lift_closing_deg(),
            evo_deg: params.exhaust.zero_lift_opening_deg(),
        };
        let gas = &params.gas;
        let r_gas = gas.gas_constant_j_per_kg_k;
        let k0 = (model.ivc_deg / TABLE_STEP_DEG).floor() as usize % N_TABLE;
        let start_deg = k0 as f64 * TABLE_STEP_DEG;
        let (v0, _, _) = vol.at(start_deg);
        let (p0, t0) = (params.intake.pressure_pa, params.intake.temperature_k);
        let m0 = p0 * v0 / (r_gas * t0);
        let mut y = [0.0; NY];
        y[M] = m0;
        y[T] = t0;
        y[MA] = m0;
        let mut exhaust_air_fraction = 1.0;
        let mut table = vec![0.0; N_TABLE];
        let mut slopes = vec![0.0; N_TABLE];
        let mut last_change = f64::INFINITY;
        for cycle in 1..=MAX_CYCLES {
            let (fuel_kg, phi) = if firing {
                let f = &params.fuel;
                let stoich = y[MA] / f.stoichiometric_air_fuel_ratio;
                let fuel = match f.metering {
                    FuelMetering::Mass => f.mass_per_cycle_kg,
                    FuelMetering::EquivalenceRatio => f.equivalence_ratio * stoich,
                };
                let phi = fuel / stoich;
                if phi.is_nan() || phi > 1.0 + 1e-9 {
                    return Err(EngineError::FuelAboveStoichiometric {
                        fuel_kg: fuel,
                        stoichiometric_fuel_kg: stoich,
                    });
                }
                (fuel, phi)
            } else {
                (0.0, 0.0)
            };
            let q_total_j = fuel_kg
                * params.fuel.lower_heating_value_j_per_kg
                * params.fuel.combustion_efficiency;
            let inputs = CycleInputs {
                q_total_j,
                exhaust_air_fraction,
                p_ref: y[M] * r_gas * y[T] / v0,
                t_ref: y[T],
                v_ref: v0,
            };
            let end = model.cycle(k0, &y, &inputs, &mut table, &mut slopes)?;
            let new_fraction = if end[ME_OUT] > 0.0 {
                (end[MA_EOUT] / end[ME_OUT]).clamp(0.0, 1.0)
            } else {
                exhaust_air_fraction
            };
            let change = [
                (end[M] - y[M]).abs() / y[M],
                (end[T] - y[T]).abs() / y[T],
                (end[MA] - y[MA]).abs() / y[M],
                (new_fraction - exhaust_air_fraction).abs(),
            ]
            .into_iter()
            .fold(0.0, f64::max);
            last_change = change;
            if change < PERIODIC_TOL {
                let u0 = y[M] * gas.internal_energy(y[T]);
                let u1 = end[M] * gas.internal_energy(end[T]);
                let report = CylinderReport {
                    cycles_to_periodic: cycle,
                    periodic_change: change,
                    start_deg,
                    trapped_mass_kg: y[M],
                    trapped_air_kg: y[MA],
                    trapped_pressure_pa: inputs.p_ref,
                    trapped_temperature_k: y[T],
                    fuel_kg,
                    equivalence_ratio: phi,
                    heat_released_j: end[QC],
                    work_j: end[W],
                    wall_heat_j: end[QW],
                    intake_enthalpy_in_j: end[HI],
                    exhaust_enthalpy_in_j: end[HE],
                    internal_energy_change_j: u1 - u0,
                    intake_mass_in_kg: end[MI_IN],
                    intake_mass_out_kg: end[MI_OUT],
                    exhaust_mass_in_kg: end[ME_IN],
                    exhaust_mass_out_kg: end[ME_OUT],
                    exhaust_air_fraction: new_fraction,
                };
                return Ok(Self {
                    params: *params,
                    table_pa: table,
                    slope_pa_per_step: slopes,
                    report,
                });
            }
            for a in [M, T, MA] {
                y[a] = end[a];
            }
            exhaust_air_fraction = new_fraction;
        }
        Err(EngineError::CylinderModelNotPeriodic {
            cycles: MAX_CYCLES,
            change: last_change,
        })
    }

    /// Cylinder pressure, Pa, at `crank_angle_rad` (any real value; periodic in 4 pi);
    /// NaN for a non-finite angle.
    pub fn pressure_pa(&self, crank_angle_rad: f64) -> f64 {
        periodic_hermite(&self.table_pa, &self.slope_pa_per_step, crank_angle_rad).0
    }

    /// d(pressure)/d(crank angle), Pa/rad, of the interpolant.
    pub fn pressure_slope_pa_per_rad(&self, crank_angle_rad: f64) -> f64 {
        periodic_hermite(&self.table_pa, &self.slope_pa_per_step, crank_angle_rad).1
    }

    /// The parameters.
    pub fn params(&self) -> &CylinderModelParams {
        &self.params
    }

    /// Energy and mass flows of the periodic cycle.
    pub fn report(&self) -> &CylinderReport {
        &self.report
    }

    /// Table nodes `(crank_angle_deg, pressure_pa)`, [`TABLE_STEP_DEG`] apart from 0 deg.
    pub fn table(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.table_pa
            .iter()
            .enumerate()
            .map(|(i, &p)| (i as f64 * TABLE_STEP_DEG, p))
    }
}
