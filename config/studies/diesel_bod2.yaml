# Thesis 3.2.2 (Fig. 3-16 ... 3-58): HD diesel, oil supply at the second ring's BOD2 =
# 20, 40, 60, 80 µm, three cycles each, flank profiles at the thesis' crank angles.
# Run: ringpack study --plan config/studies/diesel_bod2.yaml --out studies/diesel_bod2
base: config/hd_diesel_baseline.yaml
cycles: 3
set:
  output.profile_crank_angles_deg: [45.0, 110.0, 180.0, 345.0, 395.0, 540.0]
factors:
  rings.second.reservoirs.bod_m: [20.0e-6, 40.0e-6, 60.0e-6, 80.0e-6]
