# pctsptw with 50 customers: the paper's split sizes (128K / 10K / 10K, CF from the test split).
# Routes by OR-Tools (PyVRP has no minimum-prize constraint) at 500 solutions.
# Labels by LKH (TSP) and PyVRP (TSPTW), audited against exact labels.
problem: pctsptw
customers: 50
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
shard_size: 100
output: data/pctsptw50
