# pctsptw with 50 customers: the paper's split sizes (128K / 10K / 10K, CF from the test split).
# Routes by OR-Tools at 500 solutions; exact labels: LKH (TSP) with PyVRP (TSPTW) agreed
# with them on only 98.8 % of 30 PCTSPTW-20 routes' edges (the gate is 99.5 %), so the
# heuristic path is not used here (0.10 CPU-s per route against exact's 0.56).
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
annotator: exact
audit:
  annotator: exact
  fraction: 0.01
  min_routes: 200
  min_agreement: 0.995
counterfactual:
  skipping: keep
shard_size: 100
output: data/pctsptw50
