# Thesis 4.3, Table 4-8 (Fig. 4-36, 4-37): SI engine motored at 110 mbar, the top groove
# filling from 10 % over 125 cycles (one case: the base configuration).
# Run: ringpack study --plan config/studies/transient_110mbar.yaml --out studies/transient_110mbar
base: config/si_110mbar_motored.yaml
cycles: 125
set:
  output.output_interval_deg: 5.0
  output.profile_crank_angles_deg: [363.0]
