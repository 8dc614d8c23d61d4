# Thesis 4.2, Tables 4-2 ... 4-7 (Fig. 4-23 ... 4-33): SI engine motored at 150 mbar intake, the
# top ring's oil supply (TOD1-TID1-BID1-BOD1, µm) and initial groove fill from starved to
# flooded; case i is the i-th value of every factor (zipped): Table 4-(i+2).
# Run: ringpack study --plan config/studies/si_150mbar.yaml --out studies/si_150mbar
base: config/si_150mbar_motored.yaml
cycles: 3
design: zipped
factors:
  rings.top.reservoirs.tod_m: [10.0e-6, 10.0e-6, 10.0e-6, 10.0e-6, 10.0e-6, 40.0e-6]
  rings.top.reservoirs.tid_m: [10.0e-6, 10.0e-6, 10.0e-6, 10.0e-6, 40.0e-6, 40.0e-6]
  rings.top.reservoirs.bid_m: [10.0e-6, 10.0e-6, 40.0e-6, 40.0e-6, 40.0e-6, 40.0e-6]
  rings.top.reservoirs.bod_m: [10.0e-6, 40.0e-6, 40.0e-6, 40.0e-6, 40.0e-6, 40.0e-6]
  rings.top.initial_groove_oil_fill: [0.1, 0.1, 0.1, 0.9, 0.9, 0.9]
