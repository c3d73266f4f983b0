# The five parameters tuned in "Sensor-Specific Parameter Optimization for Google Cartographer".
# The paper searched min_score up to 1.0; the core's schema caps it at 0.99 (a score of 1 accepts
# nothing), so the range stops there.
name: paper5
parameters:
  - {name: constraint_builder.min_score, low: 0.5, high: 0.99, type: real}
  - {name: optimize_every_n_nodes, low: 50, high: 2000, type: int, log: true}
  - {name: max_range, low: 1.0, high: 15.0, type: real}
  - {name: min_range, low: 0.01, high: 0.1, type: real}
  - {name: submaps.num_range_data, low: 50, high: 400, type: int}
