# pctsp with 50 customers: the paper's split sizes (128K / 10K / 10K, CF from the test split).
# Routes by PyVRP (500 iterations, fixed seed; its prize model needs the full neighbourhood);
# labels by LKH on each step's contracted residual, each step compared with the best completion
# of its prefix found (best_known: 99.31 % -> 99.77 % agreement with exact labels on 16 routes at
# the same cost), audited against exact labels on 1 % of every shard (the job fails below 99.5 %
# agreement). bench/dataset_cost.py measures the settings.
problem: pctsp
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
annotator_options:
  contract_prefix: true
  best_known: true
audit:
  annotator: exact
  fraction: 0.01
  min_routes: 200
  min_agreement: 0.995
counterfactual:
  skipping: keep
shard_size: 100
output: data/pctsp50
