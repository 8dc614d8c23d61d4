//! Parameters of the 0-D cylinder model (config block `cylinder_pressure.model`) and their
//! range checks.
//!
//! Every key is required (`deny_unknown_fields`, no serde defaults). In `motored` mode the
//! `fuel` and `combustion` blocks are ignored and not range-checked; with
//! `combustion.first_fraction: 1.0` the `second_*` keys are ignored (single Wiebe); with
//! `fuel.metering: mass` the `equivalence_ratio` is ignored, with `equivalence_ratio` the
//! `mass_per_cycle_kg`.

use serde::{Deserialize, Serialize};

use super::super::pressure::PressureMode;
use super::super::{check_range_closed, check_range_open_closed, join, FieldError};

/// Cycle length, deg.
const CYCLE_DEG: f64 = 720.0;

/// Forward angular distance from `from_deg` to `to_deg` over the 720-deg cycle, in
/// `[0, 720)`.
pub(crate) fn forward_deg(from_deg: f64, to_deg: f64) -> f64 {
    (to_deg - from_deg).rem_euclid(CYCLE_DEG)
}

/// Ideal-gas properties of the cylinder charge: one gas constant, and a specific heat at
/// constant volume linear in temperature, `c_v(T) = c_v300 + slope (T - 300 K)` (slope 0:
/// constant ratio of specific heats).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelGas {
    /// Specific gas constant, J/(kg K), in (100, 1000].
    pub gas_constant_j_per_kg_k: f64,
    /// `c_v` at 300 K, J/(kg K), in (100, 5000]; `1 + R / c_v300` must be in (1, 1.67].
    pub cv_300k_j_per_kg_k: f64,
    /// `d c_v / dT`, J/(kg K^2), in [0, 1].
    pub cv_slope_j_per_kg_k2: f64,
}

impl ModelGas {
    /// `c_v(T)`, J/(kg K).
    pub fn cv(&self, temperature_k: f64) -> f64 {
        self.cv_300k_j_per_kg_k + self.cv_slope_j_per_kg_k2 * (temperature_k - 300.0)
    }

    /// Specific internal energy `u(T) = int_0^T c_v dT`, J/kg (zero at 0 K).
    pub fn internal_energy(&self, temperature_k: f64) -> f64 {
        let k = self.cv_slope_j_per_kg_k2;
        (self.cv_300k_j_per_kg_k - 300.0 * k) * temperature_k
            + 0.5 * k * temperature_k * temperature_k
    }

    /// Specific enthalpy `h = u + R T`, J/kg.
    pub fn enthalpy(&self, temperature_k: f64) -> f64 {
        self.internal_energy(temperature_k) + self.gas_constant_j_per_kg_k * temperature_k
    }

    /// Ratio of specific heats `1 + R / c_v(T)`.
    pub fn gamma(&self, temperature_k: f64) -> f64 {
        1.0 + self.gas_constant_j_per_kg_k / self.cv(temperature_k)
    }

    fn check(&self, path: &str, errs: &mut Vec<FieldError>) {
        let r = self.gas_constant_j_per_kg_k;
        let cv = self.cv_300k_j_per_kg_k;
        check_range_open_closed(
            errs,
            &join(path, "gas_constant_j_per_kg_k"),
            r,
            100.0,
            1000.0,
            "J/(kg K)",
        );
        check_range_open_closed(
            errs,
            &join(path, "cv_300k_j_per_kg_k"),
            cv,
            100.0,
            5000.0,
            "J/(kg K)",
        );
        check_range_closed(
            errs,
            &join(path, "cv_slope_j_per_kg_k2"),
            self.cv_slope_j_per_kg_k2,
            0.0,
            1.0,
            "J/(kg K^2)",
        );
        if r > 100.0 && r <= 1000.0 && cv > 100.0 && cv <= 5000.0 {
            let gamma = 1.0 + r / cv;
            if gamma > 1.67 {
                errs.push(FieldError {
                    path: join(path, "cv_300k_j_per_kg_k"),
                    message: format!(
                        "gives a ratio of specific heats 1 + gas_constant / cv_300k above 1.67 \
                         (monatomic limit), got {cv}"
                    ),
                });
            }
        }
    }
}

/// One side of the gas exchange: the manifold the valves open to and the valves.
///
/// The lift is `L = max_lift sin^2(pi s)`, `s` in [0, 1] the fraction of the lift
/// period, zero lift and zero slope at both ends. `opening_deg` and `closing_deg` are the
/// angles where the lift crosses `timing_lift_m` (published timings are quoted at a small
/// lift, often 1 mm), so the zero-lift ends lie `s_t D` outside them, with
/// `sin^2(pi s_t) = timing_lift / max_lift` and the lift period
/// `D = (closing - opening) / (1 - 2 s_t)`. The flow area is
/// `count C_d min(pi d L, pi d^2 / 4)`: the curtain area, capped at the valve's
/// inner-seat area.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ValveSide {
    /// Manifold (port) pressure, Pa, in (0, 1e7]: boost or back pressure, constant.
    pub pressure_pa: f64,
    /// Temperature of the gas that flows from the manifold into the cylinder, K, in
    /// [200, 2000].
    pub temperature_k: f64,
    /// Crank angle where the opening valve's lift reaches `timing_lift_m`, deg, in
    /// [0, 720).
    pub opening_deg: f64,
    /// Crank angle where the closing valve's lift falls to `timing_lift_m`, deg, in
    /// [0, 720); the period `(closing - opening) mod 720` must be in (0, 360].
    pub closing_deg: f64,
    /// Lift at which `opening_deg` and `closing_deg` are quoted, m, in [0, max_lift_m / 2].
    pub timing_lift_m: f64,
    /// Maximum lift, m, in (0, 0.05].
    pub max_lift_m: f64,
    /// Valve (inner seat) diameter, m, in (0, 0.3].
    pub diameter_m: f64,
    /// Valves on this side, in [1, 4].
    pub count: u32,
    /// Discharge coefficient on the flow area, in (0, 1].
    pub discharge_coefficient: f64,
}

impl ValveSide {
    /// Period from `opening_deg` to `closing_deg`, deg.
    pub fn duration_deg(&self) -> f64 {
        forward_deg(self.opening_deg, self.closing_deg)
    }

    /// Fraction `s_t` of the lift period between a zero-lift end and the timing lift.
    fn timing_fraction(&self) -> f64 {
        (self.timing_lift_m / self.max_lift_m).sqrt().asin() / std::f64::consts::PI
    }

    /// Lift period from zero lift to zero lift, deg.
    pub fn lift_duration_deg(&self) -> f64 {
        self.duration_deg() / (1.0 - 2.0 * self.timing_fraction())
    }

    /// Crank angle where the lift starts (zero lift), deg in [0, 720).
    pub fn zero_lift_opening_deg(&self) -> f64 {
        (self.opening_deg - self.timing_fraction() * self.lift_duration_deg()).rem_euclid(CYCLE_DEG)
    }

    /// Crank angle where the lift ends (zero lift), deg in [0, 720).
    pub fn zero_lift_closing_deg(&self) -> f64 {
        (self.closing_deg + self.timing_fraction() * self.lift_duration_deg()).rem_euclid(CYCLE_DEG)
    }

    /// Lift at `deg`, m.
    pub fn lift_m(&self, deg: f64) -> f64 {
        let dur = self.lift_duration_deg();
        let s = forward_deg(self.zero_lift_opening_deg(), deg) / dur;
        if s >= 1.0 {
            return 0.0;
        }
        let w = (std::f64::consts::PI * s).sin();
        self.max_lift_m * w * w
    }

    /// Effective flow area `count C_d min(pi d L, pi d^2 / 4)` at `deg`, m².
    pub fn effective_area_m2(&self, deg: f64) -> f64 {
        let d = self.diameter_m;
        let curtain = std::f64::consts::PI * d * self.lift_m(deg);
        let seat = 0.25 * std::f64::consts::PI * d * d;
        self.count as f64 * self.discharge_coefficient * curtain.min(seat)
    }

    fn check(&self, path: &str, errs: &mut Vec<FieldError>) {
        check_range_open_closed(
            errs,
            &join(path, "pressure_pa"),
            self.pressure_pa,
            0.0,
            1e7,
            "Pa",
        );
        check_range_closed(
            errs,
            &join(path, "temperature_k"),
            self.temperature_k,
            200.0,
            2000.0,
            "K",
        );
        for (key, v) in [
            ("opening_deg", self.opening_deg),
            ("closing_deg", self.closing_deg),
        ] {
            if !(0.0..CYCLE_DEG).contains(&v) {
                errs.push(FieldError {
                    path: join(path, key),
                    message: format!("must be in [0, 720) deg, got {v}"),
                });
            }
        }
        let dur = self.duration_deg();
        if self.opening_deg.is_finite()
            && self.closing_deg.is_finite()
            && !(dur > 0.0 && dur <= 360.0)
        {
            errs.push(FieldError {
                path: join(path, "closing_deg"),
                message: format!(
                    "the open period (closing_deg - opening_deg) mod 720 must be in (0, 360] \
                     deg, got {dur} for closing_deg {}",
                    self.closing_deg
                ),
            });
        }
        check_range_open_closed(
            errs,
            &join(path, "max_lift_m"),
            self.max_lift_m,
            0.0,
            0.05,
            "m",
        );
        if self.max_lift_m > 0.0 && self.max_lift_m <= 0.05 {
            check_range_closed(
                errs,
                &join(path, "timing_lift_m"),
                self.timing_lift_m,
                0.0,
                0.5 * self.max_lift_m,
                "m (half the max lift)",
            );
        }
        check_range_open_closed(
            errs,
            &join(path, "diameter_m"),
            self.diameter_m,
            0.0,
            0.3,
            "m",
        );
        if !(1..=4).contains(&self.count) {
            errs.push(FieldError {
                path: join(path, "count"),
                message: format!("must be in [1, 4], got {}", self.count),
            });
        }
        check_range_open_closed(
            errs,
            &join(path, "discharge_coefficient"),
            self.discharge_coefficient,
            0.0,
            1.0,
            "",
        );
    }
}

/// How the fuel mass per cycle is set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FuelMetering {
    /// `mass_per_cycle_kg` (a diesel's injected quantity).
    Mass,
    /// `equivalence_ratio` times the stoichiometric fuel for the fresh air trapped at
    /// intake-valve closing (a premixed SI charge).
    EquivalenceRatio,
}

/// Fuel and its chemical energy (block `fuel`, firing only).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Fuel {
    /// Mass or equivalence ratio.
    pub metering: FuelMetering,
    /// Fuel per cycle, kg, in (0, 0.01] (metering `mass`).
    pub mass_per_cycle_kg: f64,
    /// Fuel/air equivalence ratio of the trapped fresh air, in (0, 1] (metering
    /// `equivalence_ratio`).
    pub equivalence_ratio: f64,
    /// Stoichiometric air/fuel mass ratio, in (1, 100]: air consumed per fuel burnt.
    pub stoichiometric_air_fuel_ratio: f64,
    /// Lower heating value, J/kg, in [1e6, 1.5e8].
    pub lower_heating_value_j_per_kg: f64,
    /// Fraction of the fuel's chemical energy released, in (0, 1].
    pub combustion_efficiency: f64,
}

impl Fuel {
    fn check(&self, path: &str, errs: &mut Vec<FieldError>) {
        match self.metering {
            FuelMetering::Mass => check_range_open_closed(
                errs,
                &join(path, "mass_per_cycle_kg"),
                self.mass_per_cycle_kg,
                0.0,
                0.01,
                "kg",
            ),
            FuelMetering::EquivalenceRatio => check_range_open_closed(
                errs,
                &join(path, "equivalence_ratio"),
                self.equivalence_ratio,
                0.0,
                1.0,
                "",
            ),
        }
        check_range_open_closed(
            errs,
            &join(path, "stoichiometric_air_fuel_ratio"),
            self.stoichiometric_air_fuel_ratio,
            1.0,
            100.0,
            "",
        );
        check_range_closed(
            errs,
            &join(path, "lower_heating_value_j_per_kg"),
            self.lower_heating_value_j_per_kg,
            1e6,
            1.5e8,
            "J/kg",
        );
        check_range_open_closed(
            errs,
            &join(path, "combustion_efficiency"),
            self.combustion_efficiency,
            0.0,
            1.0,
            "",
        );
    }
}

/// Heat release: one or two Wiebe functions starting together (block `combustion`, firing
/// only). `x_b = f W_1 + (1 - f) W_2`,
/// `W_k = (1 - exp(-a_k s_k^(m_k + 1))) / (1 - exp(-a_k))` for `s_k` in [0, 1] and 1
/// after, `s_k = (theta - theta_s) / dtheta_k`: all the heat is released by the end of
/// the longer duration, which must come before the exhaust valve starts to lift.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Combustion {
    /// Start of heat release relative to firing TDC (360 deg), deg, in [-90, 90];
    /// negative = before TDC. Must fall between intake-valve closing and exhaust-valve
    /// opening.
    pub start_deg: f64,
    /// Fraction `f` of the heat released by the first Wiebe, in (0, 1]; 1 = single Wiebe.
    pub first_fraction: f64,
    /// First Wiebe duration, deg, in (0, 180].
    pub first_duration_deg: f64,
    /// First Wiebe efficiency parameter `a`, in (0, 50].
    pub first_wiebe_a: f64,
    /// First Wiebe form factor `m`, in [0, 10].
    pub first_wiebe_m: f64,
    /// Second Wiebe duration, deg, in (0, 180] (when `first_fraction < 1`).
    pub second_duration_deg: f64,
    /// Second Wiebe `a`, in (0, 50] (when `first_fraction < 1`).
    pub second_wiebe_a: f64,
    /// Second Wiebe `m`, in [0, 10] (when `first_fraction < 1`).
    pub second_wiebe_m: f64,
}

/// One Wiebe function.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Wiebe {
    pub start_deg: f64,
    pub duration_deg: f64,
    pub a: f64,
    pub m: f64,
}

impl Wiebe {
    /// Burn rate `dx_b/dtheta`, 1/deg: the Wiebe rate divided by `1 - exp(-a)`, so the
    /// burnt fraction reaches exactly 1 at the end of the duration (zero afterwards).
    pub fn rate_per_deg(&self, deg: f64) -> f64 {
        let s = (deg - self.start_deg) / self.duration_deg;
        if s <= 0.0 || s > 1.0 {
            return 0.0;
        }
        let sm = s.powf(self.m);
        self.a * (self.m + 1.0) / self.duration_deg * sm * (-self.a * sm * s).exp()
            / (1.0 - (-self.a).exp())
    }
}

impl Combustion {
    /// The two Wiebe functions with their weights (the second weight is 0 for a single
    /// Wiebe), angles absolute (firing TDC = 360 deg).
    pub(crate) fn wiebes(&self) -> [(f64, Wiebe); 2] {
        let start = 360.0 + self.start_deg;
        let f = self.first_fraction;
        [
            (
                f,
                Wiebe {
                    start_deg: start,
                    duration_deg: self.first_duration_deg,
                    a: self.first_wiebe_a,
                    m: self.first_wiebe_m,
                },
            ),
            (
                1.0 - f,
                Wiebe {
                    start_deg: start,
                    duration_deg: if f < 1.0 {
                        self.second_duration_deg
                    } else {
                        1.0
                    },
                    a: if f < 1.0 { self.second_wiebe_a } else { 1.0 },
                    m: if f < 1.0 { self.second_wiebe_m } else { 0.0 },
                },
            ),
        ]
    }

    fn check(&self, path: &str, errs: &mut Vec<FieldError>) {
        check_range_closed(
            errs,
            &join(path, "start_deg"),
            self.start_deg,
            -90.0,
            90.0,
            "deg",
        );
        check_range_open_closed(
            errs,
            &join(path, "first_fraction"),
            self.first_fraction,
            0.0,
            1.0,
            "",
        );
        let mut wiebe = |prefix: &str, dur: f64, a: f64, m: f64| {
            check_range_open_closed(
                errs,
                &join(path, &format!("{prefix}_duration_deg")),
                dur,
                0.0,
                180.0,
                "deg",
            );
            check_range_open_closed(
                errs,
                &join(path, &format!("{prefix}_wiebe_a")),
                a,
                0.0,
                50.0,
                "",
            );
            check_range_closed(
                errs,
                &join(path, &format!("{prefix}_wiebe_m")),
                m,
                0.0,
                10.0,
                "",
            );
        };
        wiebe(
            "first",
            self.first_duration_deg,
            self.first_wiebe_a,
            self.first_wiebe_m,
        );
        if self.first_fraction < 1.0 {
            wiebe(
                "second",
                self.second_duration_deg,
                self.second_wiebe_a,
                self.second_wiebe_m,
            );
        }
    }
}

/// Woschni (1967) wall heat transfer, Heywood (1988) eq. 12.19:
/// `h = C B^-0.2 p^0.8 T^-0.55 w^0.8` (p in kPa, B in m, T in K, w in m/s, h in W/(m² K)),
/// `w = C_1 S_p + C_2 (V_d T_r / (p_r V_r)) (p - p_mot)`, reference state r at intake-valve
/// closing, `p_mot` the adiabatic compression of it. `C_1` is `c1_gas_exchange` while a
/// valve is open, `c1_closed` otherwise; the `C_2` term acts from the start of combustion
/// to exhaust-valve opening (firing only). The wall is the head and the piston crown
/// (each one bore area) and the liner above the piston (clearance height included), at
/// one temperature.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Woschni {
    /// Leading coefficient `C`, in [0, 20] (Woschni: 3.26); 0 = adiabatic walls.
    pub coefficient: f64,
    /// `C_1` during gas exchange, in [0, 20] (Woschni: 6.18).
    pub c1_gas_exchange: f64,
    /// `C_1` during compression, combustion and expansion, in [0, 20] (Woschni: 2.28).
    pub c1_closed: f64,
    /// `C_2`, m/(s K), in [0, 0.1] (Woschni: 3.24e-3 for direct-injection and SI engines).
    pub c2_m_per_s_k: f64,
    /// Wall temperature, K, in [250, 1500].
    pub wall_temperature_k: f64,
}

impl Woschni {
    fn check(&self, path: &str, errs: &mut Vec<FieldError>) {
        for (key, v) in [
            ("coefficient", self.coefficient),
            ("c1_gas_exchange", self.c1_gas_exchange),
            ("c1_closed", self.c1_closed),
        ] {
            check_range_closed(errs, &join(path, key), v, 0.0, 20.0, "");
        }
        check_range_closed(
            errs,
            &join(path, "c2_m_per_s_k"),
            self.c2_m_per_s_k,
            0.0,
            0.1,
            "m/(s K)",
        );
        check_range_closed(
            errs,
            &join(path, "wall_temperature_k"),
            self.wall_temperature_k,
            250.0,
            1500.0,
            "K",
        );
    }
}

/// The 0-D cylinder model's parameters (config block `cylinder_pressure.model`). Bore,
/// stroke and rod come from the `engine` block.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderModelParams {
    /// Firing (fuel burnt) or motored.
    pub mode: PressureMode,
    /// Geometric compression ratio `V_max / V_c`, in (1, 50].
    pub compression_ratio: f64,
    /// Gas properties.
    pub gas: ModelGas,
    /// Intake manifold and valves.
    pub intake: ValveSide,
    /// Exhaust manifold and valves.
    pub exhaust: ValveSide,
    /// Fuel (firing only).
    pub fuel: Fuel,
    /// Heat release (firing only).
    pub combustion: Combustion,
    /// Wall heat transfer.
    pub woschni: Woschni,
}

impl CylinderModelParams {
    /// Pushes a [`FieldError`] for every out-of-range field, paths `"{path}.<block>.<key>"`.
    ///
    /// Besides the ranges on the fields: the valve events must come in the order intake
    /// closing, firing TDC (360 deg), exhaust opening, exhaust closing, intake closing (so
    /// both valves are shut from intake closing to exhaust opening), and combustion must
    /// start in that closed period.
    pub fn check(&self, path: &str, errs: &mut Vec<FieldError>) {
        let n_before = errs.len();
        check_range_open_closed(
            errs,
            &join(path, "compression_ratio"),
            self.compression_ratio,
            1.0,
            50.0,
            "",
        );
        self.gas.check(&join(path, "gas"), errs);
        let intake = join(path, "intake");
        let exhaust = join(path, "exhaust");
        self.intake.check(&intake, errs);
        self.exhaust.check(&exhaust, errs);
        self.woschni.check(&join(path, "woschni"), errs);
        let firing = self.mode == PressureMode::Firing;
        if firing {
            self.fuel.check(&join(path, "fuel"), errs);
            self.combustion.check(&join(path, "combustion"), errs);
        }
        if errs.len() != n_before {
            return;
        }
        // The zero-lift ends: both valves are shut from `ivc` to `evo`.
        let ivc = self.intake.zero_lift_closing_deg();
        let evo = self.exhaust.zero_lift_opening_deg();
        // Finite: every range above passed.
        if ivc >= 360.0 {
            errs.push(FieldError {
                path: join(&intake, "closing_deg"),
                message: format!(
                    "the intake must be shut (zero lift, at {ivc} deg) before firing TDC \
                     (360 deg), got {}",
                    self.intake.closing_deg
                ),
            });
        }
        if evo <= 360.0 {
            errs.push(FieldError {
                path: join(&exhaust, "opening_deg"),
                message: format!(
                    "the exhaust must start to lift (zero lift, at {evo} deg) after firing \
                     TDC (360 deg), got {}",
                    self.exhaust.opening_deg
                ),
            });
        }
        let closed = forward_deg(ivc, evo);
        let evc = self.exhaust.zero_lift_closing_deg();
        if forward_deg(ivc, evc) <= closed {
            errs.push(FieldError {
                path: join(&exhaust, "closing_deg"),
                message: format!(
                    "the exhaust must shut (zero lift, at {evc} deg) after it opens ({evo} \
                     deg) and before the intake shuts ({ivc} deg), got {}",
                    self.exhaust.closing_deg
                ),
            });
        }
        let ivo = self.intake.zero_lift_opening_deg();
        if forward_deg(ivc, ivo) <= closed {
            errs.push(FieldError {
                path: join(&intake, "opening_deg"),
                message: format!(
                    "the intake must start to lift (zero lift, at {ivo} deg) after the \
                     exhaust does ({evo} deg), got {}",
                    self.intake.opening_deg
                ),
            });
        }
        if firing {
            let c = &self.combustion;
            let soc = 360.0 + c.start_deg;
            let longest = if c.first_fraction < 1.0 {
                c.first_duration_deg.max(c.second_duration_deg)
            } else {
                c.first_duration_deg
            };
            if !(soc > ivc && soc + longest <= evo) {
                errs.push(FieldError {
                    path: join(&join(path, "combustion"), "start_deg"),
                    message: format!(
                        "combustion must start and end with both valves shut, after the \
                         intake shuts ({ivc} deg) and by the time the exhaust starts to lift \
                         ({evo} deg): 360 + start_deg in ({ivc}, {evo} - {longest}], got {}",
                        c.start_deg
                    ),
                });
            }
        }
    }
}
