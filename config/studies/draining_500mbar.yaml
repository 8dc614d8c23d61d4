# Thesis 4.3, Table 4-3 from 90 % fill (Fig. 4-38): SI engine firing at 500 mbar, the top
# groove draining over 125 cycles (one case).
# Run: ringpack study --plan config/studies/draining_500mbar.yaml --out studies/draining_500mbar
base: config/si_500mbar_firing.yaml
cycles: 125
set:
  output.output_interval_deg: 5.0
  output.profile_crank_angles_deg: [363.0]
  rings.top.initial_groove_oil_fill: 0.9
