# pctsptw with 20 customers: the paper's split sizes (128K / 10K / 10K, CF from the test split).
# Routes by OR-Tools (PyVRP has no minimum-prize constraint) at 500 solutions: 0.26 % mean gap to
# its own 5 s GLS on 8 instances (200: 1.4 %); labels by LKH (TSP) and PyVRP (TSPTW), audited
# against exact labels (they agreed on 336 of 336 edges of 30 PCTSPTW-20 routes).
problem: pctsptw
customers: 20
splits:
  train: 128000
  val: 10000
  test: 10000
  cf: 10000
seed: 1234
route_solver:
  name: ortools
  options:
    time_limit: null
    solution_limit: 500
annotator: lkh
audit:
  annotator: exact
  fraction: 0.01
  min_routes: 200
  min_agreement: 0.995
counterfactual:
  skipping: keep
shard_size: 250
output: data/pctsptw20
