# Thesis 3.2.3 (Fig. 3-59 ... 3-92): HD diesel, oil supply at the second ring's TOD2 =
# 20, 40, 60, 80 µm, three cycles each, flank profiles at the thesis' crank angles.
# Run: ringpack study --plan config/studies/diesel_tod2.yaml --out studies/diesel_tod2
base: config/hd_diesel_baseline.yaml
cycles: 3
set:
  output.profile_crank_angles_deg: [95.0, 180.0, 250.0, 300.0, 360.0, 445.0]
factors:
  rings.second.reservoirs.tod_m: [20.0e-6, 40.0e-6, 60.0e-6, 80.0e-6]
