# cvrp with 20 customers: the paper's split sizes (128K / 10K / 10K, CF from the test split).
# Routes by PyVRP (100 iterations, fixed seed: 0 % mean gap to OR-Tools' 5 s GLS on 8 instances,
# where OR-Tools at 1000 solutions was 0.17 % off); labels by LKH, audited against exact labels.
problem: cvrp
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
output: data/cvrp20
