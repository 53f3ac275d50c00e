# pctsptw with 50 customers: the paper's split sizes (128K / 10K / 10K, CF from the test split).
# Routes by PyVRP (500 iterations, fixed seed, skip-vehicle model of the minimum prize): -5.02 %
# mean objective against OR-Tools at 500 solutions on 4 instances (from -19.0 % to +3.15 %), at
# 0.22 vs 0.52 CPU-s; 1000 iterations changed one instance by 0.26 pp.
problem: pctsptw
customers: 50
splits:
  train: 128000
  val: 10000
  test: 10000
  cf: 10000
seed: 1234
route_solver:
  name: pyvrp
  options:
    iterations: 500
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
