//! Checks of the 0-D cylinder model: the adiabatic closed form, the energy and mass
//! balances of the periodic cycle, step convergence, the orifice and the config checks.

use super::*;

/// An HD diesel model block in YAML flow style (fits any indentation): the values of
/// `config/hd_diesel_baseline.yaml`.
pub(crate) const HD_MODEL_FLOW: &str = "{mode: firing, compression_ratio: 17.0, \
     gas: {gas_constant_j_per_kg_k: 287.0, cv_300k_j_per_kg_k: 718.0, cv_slope_j_per_kg_k2: 0.19}, \
     intake: {pressure_pa: 2.8e5, temperature_k: 320.0, opening_deg: 705.0, closing_deg: 215.0, \
              timing_lift_m: 1.0e-3, max_lift_m: 0.0113, diameter_m: 0.045, count: 2, discharge_coefficient: 0.6}, \
     exhaust: {pressure_pa: 2.5e5, temperature_k: 850.0, opening_deg: 490.0, closing_deg: 15.0, \
               timing_lift_m: 1.0e-3, max_lift_m: 0.0105, diameter_m: 0.042, count: 2, discharge_coefficient: 0.6}, \
     fuel: {metering: mass, mass_per_cycle_kg: 2.9e-4, equivalence_ratio: 1.0, \
            stoichiometric_air_fuel_ratio: 14.5, lower_heating_value_j_per_kg: 42.8e6, \
            combustion_efficiency: 0.98}, \
     combustion: {start_deg: -3.0, first_fraction: 0.1, first_duration_deg: 10.0, \
                  first_wiebe_a: 6.9, first_wiebe_m: 2.0, second_duration_deg: 70.0, \
                  second_wiebe_a: 6.9, second_wiebe_m: 1.0}, \
     woschni: {coefficient: 3.26, c1_gas_exchange: 6.18, c1_closed: 2.28, c2_m_per_s_k: 3.24e-3, \
               wall_temperature_k: 450.0}}";

pub(crate) fn hd_params() -> CylinderModelParams {
    serde_yaml_ng::from_str(HD_MODEL_FLOW).unwrap()
}

pub(crate) fn hd_geometry() -> SliderCrank {
    SliderCrank {
        bore_m: 0.140,
        stroke_m: 0.169,
        rod_length_m: 0.262,
        pin_offset_m: 0.0,
    }
}

fn adiabatic_motored() -> CylinderModelParams {
    let mut p = hd_params();
    p.mode = PressureMode::Motored;
    p.woschni.coefficient = 0.0;
    p.gas.cv_slope_j_per_kg_k2 = 0.0;
    p
}

fn deg_rad(d: f64) -> f64 {
    d.to_radians()
}

#[test]
fn adiabatic_closed_valve_compression_and_expansion_follow_p_v_gamma() {
    let p = adiabatic_motored();
    let g = hd_geometry();
    let c = CylinderCycle::new(&p, &g, 1800.0).unwrap();
    let vol = Volume::new(&g, p.compression_ratio).unwrap();
    let gamma = p.gas.gamma(300.0);
    let ivc = p.intake.zero_lift_closing_deg();
    let evo = p.exhaust.zero_lift_opening_deg();
    let first = (ivc / TABLE_STEP_DEG).ceil() as usize + 1;
    let last = (evo / TABLE_STEP_DEG).floor() as usize;
    let pv = |i: usize| {
        let deg = i as f64 * TABLE_STEP_DEG;
        c.pressure_pa(deg_rad(deg)) * vol.at(deg).0.powf(gamma)
    };
    let reference = pv(first);
    let mut worst: f64 = 0.0;
    for i in first..=last {
        worst = worst.max((pv(i) / reference - 1.0).abs());
    }
    assert!(worst < 1e-10, "p V^gamma varies by {worst:e}");
    // And the peak is at TDC, the closed form p_ivc (V_ivc / V_c)^gamma.
    let p_ivc = c.pressure_pa(deg_rad(first as f64 * TABLE_STEP_DEG));
    let v_ivc = vol.at(first as f64 * TABLE_STEP_DEG).0;
    let closed_form = p_ivc * (v_ivc / vol.clearance_m3).powf(gamma);
    let p_tdc = c.pressure_pa(deg_rad(360.0));
    assert!(
        (p_tdc / closed_form - 1.0).abs() < 1e-10,
        "{p_tdc} vs {closed_form}"
    );
}

#[test]
fn wall_heat_loss_lowers_the_motored_peak() {
    let g = hd_geometry();
    let adiabatic = CylinderCycle::new(&adiabatic_motored(), &g, 1800.0).unwrap();
    let mut p = adiabatic_motored();
    p.woschni.coefficient = 3.26;
    let cooled = CylinderCycle::new(&p, &g, 1800.0).unwrap();
    let a = adiabatic.pressure_pa(deg_rad(360.0));
    let b = cooled.pressure_pa(deg_rad(360.0));
    assert!(b < a && b > 0.8 * a, "{b} vs {a}");
    assert!(cooled.report().wall_heat_j > 0.0);
}

fn assert_balances(c: &CylinderCycle, scale_j: f64) {
    let r = c.report();
    let e = r.energy_residual_j();
    assert!(
        e.abs() < 1e-8 * scale_j,
        "energy residual {e} J of {scale_j} J"
    );
    // Periodic: the internal energy and the mass return to their start values.
    assert!(
        r.internal_energy_change_j.abs() < 1e-7 * scale_j,
        "dU = {} J",
        r.internal_energy_change_j
    );
    assert!(
        r.net_mass_in_kg().abs() < 1e-8 * r.trapped_mass_kg,
        "net mass {} kg",
        r.net_mass_in_kg()
    );
    // So the heat released is the work, the wall heat and the enthalpy leaving.
    let out = r.work_j + r.wall_heat_j - r.intake_enthalpy_in_j - r.exhaust_enthalpy_in_j;
    assert!((r.heat_released_j - out).abs() < 1e-7 * scale_j);
    assert!(r.periodic_change < PERIODIC_TOL);
}

#[test]
fn firing_cycle_balances_energy_and_mass() {
    let p = hd_params();
    let c = CylinderCycle::new(&p, &hd_geometry(), 1800.0).unwrap();
    let r = *c.report();
    let q_fuel = p.fuel.mass_per_cycle_kg
        * p.fuel.lower_heating_value_j_per_kg
        * p.fuel.combustion_efficiency;
    // Both Wiebes are complete by their ends (the second at 67 deg ATDC, before the
    // exhaust valve lifts): the fuel energy is released to the integrator's round-off.
    assert!((r.heat_released_j / q_fuel - 1.0).abs() < 1e-9, "{r:?}");
    assert_balances(&c, q_fuel);
    assert!(r.work_j > 0.3 * q_fuel && r.work_j < 0.6 * q_fuel, "{r:?}");
    assert!(r.wall_heat_j > 0.0 && r.exhaust_enthalpy_in_j < 0.0);
    assert!(r.equivalence_ratio > 0.3 && r.equivalence_ratio < 1.0);
}

#[test]
fn motored_cycle_balances_energy_and_mass() {
    let mut p = hd_params();
    p.mode = PressureMode::Motored;
    let c = CylinderCycle::new(&p, &hd_geometry(), 1800.0).unwrap();
    let r = *c.report();
    assert_eq!(r.heat_released_j, 0.0);
    let scale = r.work_j.abs() + r.wall_heat_j.abs() + r.intake_enthalpy_in_j.abs();
    assert_balances(&c, scale);
    // Pumping with exhaust below boost gives positive net work, friction-free.
    assert!(r.exhaust_air_fraction > 1.0 - 1e-12);
}

#[test]
fn equivalence_ratio_metering_burns_the_trapped_air() {
    let mut p = hd_params();
    p.fuel.metering = FuelMetering::EquivalenceRatio;
    p.fuel.equivalence_ratio = 1.0;
    p.combustion.first_fraction = 1.0;
    p.combustion.first_duration_deg = 60.0;
    p.combustion.first_wiebe_a = 5.0;
    let c = CylinderCycle::new(&p, &hd_geometry(), 1800.0).unwrap();
    let r = c.report();
    assert!((r.equivalence_ratio - 1.0).abs() < 1e-12);
    assert!((r.fuel_kg * 14.5 / r.trapped_air_kg - 1.0).abs() < 1e-12);
    // Nearly all the air is burnt: the exhaust leaves with the unburnt exp(-5) share.
    assert!(r.exhaust_air_fraction < 0.05, "{}", r.exhaust_air_fraction);
}

#[test]
fn too_much_fuel_is_an_error() {
    let mut p = hd_params();
    p.fuel.mass_per_cycle_kg = 2e-3;
    let e = CylinderCycle::new(&p, &hd_geometry(), 1800.0).unwrap_err();
    assert!(
        matches!(e, EngineError::FuelAboveStoichiometric { fuel_kg, stoichiometric_fuel_kg }
            if fuel_kg == 2e-3 && stoichiometric_fuel_kg < 1e-3),
        "{e:?}"
    );
}

#[test]
fn table_interpolates_with_the_ode_slopes() {
    let c = CylinderCycle::new(&hd_params(), &hd_geometry(), 1800.0).unwrap();
    for deg in [10.0, 215.05, 300.0, 362.03, 371.0, 495.0, 520.0, 715.0] {
        let th = deg_rad(deg);
        let h = 1e-6;
        let fd = (c.pressure_pa(th + h) - c.pressure_pa(th - h)) / (2.0 * h);
        let s = c.pressure_slope_pa_per_rad(th);
        assert!(
            (s - fd).abs() < 1e-4 * (fd.abs() + 1e5),
            "{deg}: {s} vs {fd}"
        );
        for k in [-1.0, 2.0] {
            let q = c.pressure_pa(th + k * 4.0 * PI);
            assert!((q - c.pressure_pa(th)).abs() < 1e-9 * q);
        }
    }
    // Node slopes agree with the nodes' differences (the ODE's dp/dtheta is the slope).
    let nodes: Vec<(f64, f64)> = c.table().collect();
    for i in [2000usize, 3610, 3700, 4950, 5100] {
        let fd = (nodes[i + 1].1 - nodes[i - 1].1) / 2.0;
        let s = c.slope_pa_per_step[i];
        assert!((s - fd).abs() < 2e-3 * (fd.abs() + 1e3), "{i}: {s} vs {fd}");
    }
}

#[test]
fn orifice_function_limits() {
    let g: f64 = 1.4;
    let choked = g.sqrt() * (2.0 / (g + 1.0)).powf((g + 1.0) / (2.0 * (g - 1.0)));
    assert!((orifice_psi(0.1, g) - choked).abs() < 1e-12);
    assert!(
        (orifice_psi(0.5, g) - choked).abs() < 1e-12,
        "0.5 is below r* = 0.528"
    );
    assert_eq!(orifice_psi(1.0, g), 0.0);
    // Continuous at the band edge, monotone in 1 - r.
    let e = ORIFICE_LINEAR_BAND;
    let inside = orifice_psi(1.0 - e * (1.0 - 1e-9), g);
    let outside = orifice_psi(1.0 - e * (1.0 + 1e-9), g);
    assert!((inside - outside).abs() < 1e-6 * outside);
    let mut prev = 0.0;
    for k in 1..2000 {
        let r = 1.0 - k as f64 * 1e-5;
        let v = orifice_psi(r, g);
        assert!(v > prev, "{r}");
        prev = v;
    }
}

#[test]
fn valve_lift_and_area() {
    let v = hd_params().exhaust;
    // The timing angles are at the timing lift, the zero-lift ends further out.
    assert!(
        (v.lift_m(490.0) - 1e-3).abs() < 1e-12,
        "{}",
        v.lift_m(490.0)
    );
    assert!((v.lift_m(15.0) - 1e-3).abs() < 1e-12, "{}", v.lift_m(15.0));
    let (open0, close0) = (v.zero_lift_opening_deg(), v.zero_lift_closing_deg());
    assert!(
        open0 < 490.0 && close0 > 15.0 && close0 < 100.0,
        "{open0} {close0}"
    );
    assert!(v.lift_m(open0) < 1e-15 && v.lift_m(close0) < 1e-12);
    assert!((forward_deg(open0, close0) - v.lift_duration_deg()).abs() < 1e-9);
    assert_eq!(v.lift_m(100.0), 0.0);
    assert_eq!(v.lift_m(open0 - 1.0), 0.0);
    let mid = open0 + 0.5 * v.lift_duration_deg();
    assert!((v.lift_m(mid) - v.max_lift_m).abs() < 1e-15);
    let seat = 2.0 * 0.6 * 0.25 * PI * 0.042 * 0.042;
    assert!((v.effective_area_m2(mid) - seat).abs() < 1e-15);
    let low = v.effective_area_m2(495.0);
    assert!((low - 2.0 * 0.6 * PI * 0.042 * v.lift_m(495.0)).abs() < 1e-15);
}

#[test]
fn integration_converges_with_the_step() {
    // Halving the RK4 step changes pressures and work by less than 1e-5 relative. (The
    // right-hand side switches at some angles: Woschni's C1 at the valve events, the
    // seat-area cap, the choked limit, the Wiebe ends; RK4 is first order across a
    // switch, so the error is not the smooth-case 1/16 per halving.)
    let p = hd_params();
    let g = hd_geometry();
    let c = CylinderCycle::new(&p, &g, 1800.0).unwrap();
    let fine = CylinderCycle::with_substeps(&p, &g, 1800.0, 2 * RK4_SUBSTEPS).unwrap();
    for deg in [300.0, 365.0, 372.0, 420.0, 500.0, 530.0] {
        let a = c.pressure_pa(deg_rad(deg));
        let b = fine.pressure_pa(deg_rad(deg));
        assert!((a / b - 1.0).abs() < 1e-5, "{deg}: {a} vs {b}");
    }
    let wa = c.report().work_j;
    let wb = fine.report().work_j;
    assert!((wa / wb - 1.0).abs() < 1e-5, "{wa} vs {wb}");
}

#[test]
fn check_names_key_paths() {
    let mut p = hd_params();
    p.compression_ratio = 0.5;
    p.intake.count = 0;
    p.exhaust.discharge_coefficient = 1.5;
    p.fuel.mass_per_cycle_kg = -1.0;
    p.combustion.second_wiebe_m = f64::NAN;
    p.woschni.wall_temperature_k = 10.0;
    p.gas.cv_300k_j_per_kg_k = 200.0;
    let mut errs = Vec::new();
    p.check("cylinder_pressure.model", &mut errs);
    let paths: Vec<&str> = errs.iter().map(|e| e.path.as_str()).collect();
    for k in [
        "compression_ratio",
        "intake.count",
        "exhaust.discharge_coefficient",
        "fuel.mass_per_cycle_kg",
        "combustion.second_wiebe_m",
        "woschni.wall_temperature_k",
        "gas.cv_300k_j_per_kg_k",
    ] {
        let full = format!("cylinder_pressure.model.{k}");
        assert!(paths.contains(&full.as_str()), "{k} missing in {paths:?}");
    }
    // Motored ignores fuel and combustion; a single Wiebe ignores the second.
    let mut m = hd_params();
    m.mode = PressureMode::Motored;
    m.fuel.mass_per_cycle_kg = -1.0;
    m.combustion.start_deg = 500.0;
    let mut errs = Vec::new();
    m.check("m", &mut errs);
    assert!(errs.is_empty(), "{errs:?}");
    let mut s = hd_params();
    s.combustion.first_fraction = 1.0;
    s.combustion.second_wiebe_a = -1.0;
    let mut errs = Vec::new();
    s.check("m", &mut errs);
    assert!(errs.is_empty(), "{errs:?}");
}

#[test]
fn check_valve_event_order() {
    type Edit = fn(&mut CylinderModelParams);
    let cases: [(&str, Edit); 5] = [
        ("m.intake.closing_deg", |p| p.intake.closing_deg = 400.0),
        ("m.exhaust.opening_deg", |p| {
            p.exhaust.opening_deg = 350.0;
            p.exhaust.closing_deg = 690.0;
        }),
        ("m.exhaust.closing_deg", |p| p.exhaust.closing_deg = 300.0),
        ("m.intake.opening_deg", |p| {
            p.intake.opening_deg = 480.0;
            p.intake.closing_deg = 120.0;
        }),
        ("m.combustion.start_deg", |p| {
            p.intake.closing_deg = 300.0;
            p.combustion.start_deg = -80.0;
        }),
    ];
    for (path, edit) in cases {
        let mut p = hd_params();
        edit(&mut p);
        let mut errs = Vec::new();
        p.check("m", &mut errs);
        assert!(errs.iter().any(|e| e.path == path), "{path}: {errs:?}");
    }
    let mut p = hd_params();
    p.intake.closing_deg = 200.0;
    p.intake.opening_deg = 300.0;
    let mut errs = Vec::new();
    p.check("m", &mut errs);
    assert!(
        errs.iter()
            .any(|e| e.path == "m.intake.closing_deg" && e.message.contains("open period")),
        "{errs:?}"
    );
}
