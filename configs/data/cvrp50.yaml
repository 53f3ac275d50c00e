# cvrp with 50 customers: the paper's split sizes (128K / 10K / 10K, CF from the test split).
# Routes by PyVRP (500 iterations over a 20-neighbour granular neighbourhood, fixed seed);
# labels by LKH on each step's contracted residual with 3-opt moves (1.66x faster labels than
# LKH's 5-opt on 40 routes, 4 of 2,274 edges changed), audited against exact labels on 1 % of
# every 4th shard and at least 200 routes per split (the job fails below 99.5 % agreement):
# 920 audited routes (52K edges) instead of 1,880, 1.07x cheaper. bench/dataset_cost.py and
# bench/label_candidates.py measure the settings.
problem: cvrp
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
    neighbours: 20
annotator: lkh
annotator_options:
  contract_prefix: true
  move_type: 3
audit:
  annotator: exact
  fraction: 0.01
  min_routes: 200
  min_agreement: 0.995
  shard_stride: 4
counterfactual:
  skipping: keep
shard_size: 100
output: data/cvrp50
