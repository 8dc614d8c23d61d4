# Thesis 4.1, Tables 4-2 ... 4-7 (Fig. 4-4 ... 4-21): SI engine firing at 500 mbar intake, the
# top ring's oil supply (TOD1-TID1-BID1-BOD1, µm) and initial groove fill from starved to
# flooded; case i is the i-th value of every factor (zipped): Table 4-(i+2).
# Run: ringpack study --plan config/studies/si_500mbar.yaml --out studies/si_500mbar
base: config/si_500mbar_firing.yaml
cycles: 3
design: zipped
factors:
  rings.top.reservoirs.tod_m: [10.0e-6, 10.0e-6, 10.0e-6, 10.0e-6, 10.0e-6, 40.0e-6]
  rings.top.reservoirs.tid_m: [10.0e-6, 10.0e-6, 10.0e-6, 10.0e-6, 40.0e-6, 40.0e-6]
  rings.top.reservoirs.bid_m: [10.0e-6, 10.0e-6, 40.0e-6, 40.0e-6, 40.0e-6, 40.0e-6]
  rings.top.reservoirs.bod_m: [10.0e-6, 40.0e-6, 40.0e-6, 40.0e-6, 40.0e-6, 40.0e-6]
  rings.top.initial_groove_oil_fill: [0.1, 0.1, 0.1, 0.9, 0.9, 0.9]
