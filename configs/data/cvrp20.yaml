# cvrp with 20 customers: the paper's split sizes (128K / 10K / 10K, CF from the test split).
# Route solver bounded by a deterministic solution limit. CVRP needs more solutions than the
# other problems: at 1000 the mean objective gap to OR-Tools' own 5 s GLS is 0.17 % (30 instances; 500 solutions: 0.90 %).
problem: cvrp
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
    solution_limit: 1000
annotator: exact
shard_size: 1000
output: data/cvrp20
