# tsptw with 20 customers: the paper's split sizes (128K / 10K / 10K, CF from the test split).
# Routes by PyVRP (100 iterations, fixed seed: 0.04 s per route at 0 % mean gap to OR-Tools'
# 5 s GLS, bench/solvers.py); labels by LKH's fast path, audited against exact labels on 1 %
# of every shard (the job fails below 99.5 % agreement). Shards of 250 take minutes.
problem: tsptw
customers: 20
splits:
  train: 128000
  val: 10000
  test: 10000
  cf: 10000
seed: 1234
route_solver:
  name: pyvrp
  options:
    iterations: 100
annotator: lkh
audit:
  annotator: exact
  fraction: 0.01
  min_routes: 200
  min_agreement: 0.995
counterfactual:
  skipping: keep
shard_size: 250
output: data/tsptw20
