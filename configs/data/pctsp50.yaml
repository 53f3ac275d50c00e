# pctsp with 50 customers: the paper's split sizes (128K / 10K / 10K, CF from the test split).
# Route solver bounded by a deterministic solution limit: 500 solutions keep the mean
# objective gap to OR-Tools' own 5 s GLS below 1.5 % at N = 20 and 50 (bench/solvers.py).
problem: pctsp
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
shard_size: 1000
output: data/pctsp50
