# SI engine at 110 mbar intake, motored: thesis chapter 4.3 (Ke Jia, MIT 2009), the transient
# filling of the top groove (Figs. 4-34 to 4-37). Engine of Table 4-1 (bore 86.6 mm, stroke
# 88.0 mm, rod 158 mm, 3500 rpm); oil reservoirs of Table 4-8 (5-5-5-40 um). The thesis
# gives the 110 mbar pressure only as a plot (Fig. 4-34): the peak here is the 150 mbar peak
# (3.2 bar, Fig. 4-22) scaled by 110/150, 3.2e5 * 110 / 150 = 2.35e5 Pa (motored peak
# pressure is proportional to the intake pressure at a fixed exponent).
#
# Rings, lands, fluids and numerics are those of si_500mbar_firing.yaml (see its comments);
# the cylinder pressure, the temperatures and the top ring's reservoirs differ. SI units;
# floats with a decimal point (ROS doubles). Key reference: docs/config.md.
ringpack:
  ros__parameters:
    engine:
      bore_m: 0.0866         # Table 4-1
      stroke_m: 0.0880       # Table 4-1
      rod_length_m: 0.158    # Table 4-1
      pin_offset_m: 0.0      # thesis gives none; 0 (a typical SI offset of ~0.5 mm is left out)
      speed_rpm: 3500.0      # Table 4-1
    cylinder_pressure:
      source: synthetic      # the thesis uses a measured trace, not published as data
      csv_path: ""           # columns crank_angle_deg,pressure_pa (used when source is csv)
      synthetic:
        mode: motored                  # fuel shut off (thesis 4.2: engine braking during a deceleration)
        intake_pressure_pa: 1.1e4      # thesis 4.3: 110 mbar intake
        exhaust_pressure_pa: 1.05e5    # typical part-load exhaust back pressure, just above atmospheric
        peak_pressure_pa: 2.35e5       # Fig. 4-34 (plot only): 3.2e5 Pa (150 mbar, Fig. 4-22) scaled by 110/150
        compression_ratio: 10.0        # typical SI compression ratio of the period; not in the thesis
        polytropic_exponent: 1.3       # unused when motored: the exponent is solved from the peak, ln(peak/intake)/ln(compression_ratio) = 1.33
        combustion_start_deg: -15.0    # unused when motored (as the 500 mbar firing case)
        combustion_duration_deg: 55.0  # unused when motored
        wiebe_a: 5.0                   # unused when motored
        wiebe_m: 2.0                   # unused when motored
    piston_kinematics:
      source: slider_crank   # from the engine geometry above
      csv_path: ""           # used when source is csv

    crankcase_pressure_pa: 101325.0   # thesis 4.1: "crankcase pressure remains near atmospheric"
    crankcase_temperature_k: 360.0    # typical crankcase gas temperature (sump at about 90 C)

    gas:
      gas_constant_j_per_kg_k: 287.0     # air; stoichiometric SI exhaust gas differs by < 1 %
      heat_capacity_ratio: 1.35          # hot air/combustion gas (1.4 cold)
      viscosity_ref_pa_s: 1.716e-5       # Sutherland's law for air (White, Viscous Fluid Flow)
      viscosity_ref_temperature_k: 273.15  # reference temperature of the 1.716e-5 Pa s above
      sutherland_constant_k: 110.4       # Sutherland constant of air (White)

    oil:
      # Thesis gives no oil; the same SAE 15W-40-like Vogel fit as the HD baseline (0.095 Pa s
      # at 40 C, 0.0125 Pa s at 100 C; checked in hd_diesel_baseline.yaml), so that the
      # example engines differ only in engine and rings.
      density_kg_per_m3: 850.0   # typical engine oil density at operating temperature
      vogel_a_pa_s: 7.06e-5      # fit, see hd_diesel_baseline.yaml
      vogel_b_k: 1103.0          # fit
      vogel_c_k: 160.0           # fit

    contact:
      roughness_m: 0.4e-6              # typical combined RMS roughness of ring and groove flanks
      asperity_coefficient_pa: 2000.0  # Greenwood-Tripp/Hu K_c, as the HD baseline (thesis eqs. 2.14-2.16)
      asperity_exponent: 6.804         # Hu et al. fit (thesis eq. 2.16)
      min_clearance_m: 0.01e-6         # numerical floor, 1/40 of the roughness (closure, MODEL.md)

    top_land:
      radial_clearance_m: 0.40e-3  # typical cold top-land clearance of an 86.6 mm aluminium piston
      height_m: 5.0e-3             # typical passenger-car SI top land height
      temperature_k: 430.0         # typical; motored, so cooler than firing (480 K) but still warm from the preceding load
      bore_expansion_m: 10.0e-6    # typical hot liner growth relative to the piston, top of the liner

    ring_names: [top, second, oil_control]   # thesis 4.1: two compression rings and a U-flex OCR

    rings:
      top:
        height_m: 1.2e-3             # typical modern SI top ring height (1.2 mm)
        width_m: 3.5e-3              # typical radial width for an 86.6 mm bore
        groove_height_m: 1.24e-3     # 40 um axial clearance, typical; BOD1 = 40 um (Table 4-3) then fills the lower flank gap
        groove_back_clearance_m: 0.4e-3   # typical
        density_kg_per_m3: 7800.0    # steel (typical nitrided steel top ring)
        elastic_modulus_pa: 2.1e11   # steel
        tension_n: 8.0               # typical low-tension SI top ring
        gap_area_m2: 0.07e-6         # about end gap x 0.3 mm effective passage height
        end_gap_m: 0.25e-3           # typical cold end gap
        static_twist_rad: 0.0        # thesis gives none; untwisted
        keystone_angle_rad: 0.0      # rectangular ring (typical SI top ring)
        groove_keystone_angle_rad: 0.0  # square groove
        groove_tilt_rad: 0.0         # thesis gives none
        upper_id_cut: {length_m: 0.0, depth_m: 0.0}         # none
        upper_od_cut: {length_m: 0.1e-3, depth_m: 0.02e-3}  # typical edge break of the groove at the land OD
        lower_id_cut: {length_m: 0.0, depth_m: 0.0}         # none
        lower_od_cut: {length_m: 0.1e-3, depth_m: 0.02e-3}  # as upper_od_cut
        face_contact_offset_m: 0.0   # symmetric barrel face
        friction_coefficient: 0.1    # typical boundary friction coefficient (closure)
        friction_velocity_scale_m_per_s: 0.1  # regularisation only: far below the mean piston speed of 10 m/s
        bore_expansion_m: 10.0e-6    # typical, as at the top land
        groove_temperature_k: 420.0  # typical motored value (460 K firing)
        initial_groove_oil_fill: 0.1 # Table 4-8 gives none; 4.3 starts the filling from a nearly dry groove, 10 % as Table 4-3
        reservoirs:                  # Table 4-8
          tod_m: 5.0e-6
          tid_m: 5.0e-6
          bid_m: 5.0e-6
          bod_m: 40.0e-6
        inner_reservoirs_follow_groove_oil: false # TID/BID fixed, as in the thesis' runs (4.3)
        land_below:                  # second land
          radial_clearance_m: 0.30e-3  # typical
          height_m: 3.5e-3             # typical SI second land height
          temperature_k: 410.0         # typical motored value (440 K firing)
          bore_expansion_m: 8.0e-6     # typical, as at the second ring
      second:
        height_m: 1.5e-3             # typical SI second ring height
        width_m: 3.6e-3              # typical radial width
        groove_height_m: 1.54e-3     # 40 um axial clearance, typical
        groove_back_clearance_m: 0.45e-3  # typical
        density_kg_per_m3: 7300.0    # grey cast iron (typical Napier second ring)
        elastic_modulus_pa: 1.0e11   # grey cast iron
        tension_n: 7.0               # typical SI second ring tension
        gap_area_m2: 0.15e-6         # about end gap x 0.33 mm
        end_gap_m: 0.45e-3           # typical: wider than the top ring's to vent the second land
        static_twist_rad: 0.0        # thesis 1.2 says Napier rings have a positive static twist but gives no value; 0 here
        keystone_angle_rad: 0.0      # rectangular base shape (thesis 1.2, Fig. 1-3: typical SI second rings)
        groove_keystone_angle_rad: 0.0  # square groove
        groove_tilt_rad: 0.0         # thesis gives none
        upper_id_cut: {length_m: 0.0, depth_m: 0.0}         # none
        upper_od_cut: {length_m: 0.1e-3, depth_m: 0.02e-3}  # typical groove edge break
        lower_id_cut: {length_m: 0.0, depth_m: 0.0}         # none
        lower_od_cut: {length_m: 0.1e-3, depth_m: 0.02e-3}  # groove edge break; the Napier hook itself is not modelled
        face_contact_offset_m: -0.6e-3  # taper face: contact near the lower edge (half height 0.75 mm)
        friction_coefficient: 0.1    # as the top ring
        friction_velocity_scale_m_per_s: 0.1  # as the top ring
        bore_expansion_m: 8.0e-6     # typical, less than at the top ring
        groove_temperature_k: 400.0  # typical motored value (430 K firing)
        initial_groove_oil_fill: 0.1 # not given for ring 2; 10 % as ring 1
        reservoirs:                  # not given for ring 2 in ch. 4; Table 3-1's 10 um
          tod_m: 10.0e-6
          tid_m: 10.0e-6
          bid_m: 10.0e-6
          bod_m: 10.0e-6
        inner_reservoirs_follow_groove_oil: false # TID/BID fixed, as in the thesis' runs (4.3)
        land_below:                  # third land
          radial_clearance_m: 0.25e-3  # typical
          height_m: 3.0e-3             # typical SI third land height
          temperature_k: 395.0         # typical motored value (420 K firing)
          bore_expansion_m: 6.0e-6     # typical, as at the oil ring
      oil_control:
        height_m: 2.5e-3             # typical U-flex oil ring height for this bore
        width_m: 2.8e-3              # typical U-flex radial width
        groove_height_m: 2.54e-3     # 40 um axial clearance, typical
        groove_back_clearance_m: 0.3e-3   # typical
        density_kg_per_m3: 7800.0    # steel (U-flex is a one-piece steel ring)
        elastic_modulus_pa: 2.1e11   # steel
        tension_n: 25.0              # typical low-tension SI oil ring
        gap_area_m2: 0.12e-6         # about end gap x 0.3 mm
        end_gap_m: 0.4e-3            # typical
        static_twist_rad: 0.0        # symmetric section
        keystone_angle_rad: 0.0      # rectangular envelope
        groove_keystone_angle_rad: 0.0  # square groove
        groove_tilt_rad: 0.0         # thesis gives none
        upper_id_cut: {length_m: 0.0, depth_m: 0.0}         # none
        upper_od_cut: {length_m: 0.1e-3, depth_m: 0.02e-3}  # typical groove edge break
        lower_id_cut: {length_m: 0.0, depth_m: 0.0}         # none
        lower_od_cut: {length_m: 0.1e-3, depth_m: 0.02e-3}  # as upper_od_cut
        face_contact_offset_m: 0.0   # two symmetric rails
        friction_coefficient: 0.1    # as the top ring
        friction_velocity_scale_m_per_s: 0.1  # as the top ring
        bore_expansion_m: 6.0e-6     # typical, least at the lowest ring
        groove_temperature_k: 390.0  # typical motored value (410 K firing)
        initial_groove_oil_fill: 0.1 # not given for ring 3; 10 % as ring 1
        reservoirs:                  # not given for ring 3 in ch. 4; Table 3-1's 5 um
          tod_m: 5.0e-6
          tid_m: 5.0e-6
          bid_m: 5.0e-6
          bod_m: 5.0e-6
        inner_reservoirs_follow_groove_oil: false # TID/BID fixed, as in the thesis' runs (4.3)
        land_below:                  # skirt above the crankcase (only its clearance is used)
          radial_clearance_m: 0.03e-3  # typical hot-running skirt clearance of an aluminium SI piston
          height_m: 5.0e-3             # nominal; not used for the last land
          temperature_k: 385.0         # typical, between the OCR groove and the crankcase
          bore_expansion_m: 6.0e-6     # as at the oil ring

    solver:
      cells_per_flank: 40          # as the HD baseline
      max_step_deg: 0.25           # at most one input interval
      min_step_deg: 1.0e-8         # below this the step is reported as failed (1e-5 was too coarse: docs/config.md)
      newton_tolerance: 1.0e-10    # scaled residual, max norm
      max_newton_iterations: 12    # before the step is cut
      time_scheme: esdirk4         # fourth order, five implicit stages per step (L-stable): keeps the rings' twist oscillations at a fifth of TR-BDF2's steps (tr_bdf2, bdf2: second order; backward_euler: first)
      local_error_tolerance: 3.0e-6  # adaptive step: largest local error relative to each unknown's scale; 3e-6 meets the issue-5 accuracy criteria on the first cycle with esdirk4 (docs/config.md); 0 = off
      flank_pressure_error_factor: 10.0  # the flank cell pressures' local error may be 10x the tolerance: 20-30 % fewer steps, still within the issue-5 criteria on the first cycle (docs/config.md)
      jacobian_reuse: true         # keep the factorised Newton matrix while its steps contract the residual (chord iterations): 6 instead of 14 factorisations a step, 15 % less time on the HD baseline (docs/config.md); false: a fresh Jacobian every iteration
      flank_grid_clustering: 0.0    # equal cells; 0.75 grades them towards the flank ends and converges the per-cycle oil flows faster, but its gas balance floor (4e-9 over a cycle) is above the conservation tests' 1e-9 (docs/model.md, "Spatial convergence")

    output:
      input_interval_deg: 0.25     # input samples per crank angle
      output_interval_deg: 0.5     # issue 2: CSV rows every 0.5 deg by default
      profile_crank_angles_deg: [0.0, 180.0, 355.0, 363.0, 370.0, 540.0]  # gas exchange TDC, BDC, around firing TDC (363 as thesis Fig. 4-36), BDC
