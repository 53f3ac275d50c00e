# pctsp with 20 customers: the paper's split sizes (128K / 10K / 10K, CF from the test split).
# Routes by PyVRP (100 iterations, fixed seed; the minimum prize modelled exactly by a skip vehicle):
# 0.00 % mean gap to OR-Tools' 5 s GLS, 2.0 CPU-h for the dataset where OR-Tools at 100 solutions
# was +0.48 % and 2.5 CPU-h (bench/dataset_cost.py); labels by LKH, audited against exact labels.
problem: pctsp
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
output: data/pctsp20
