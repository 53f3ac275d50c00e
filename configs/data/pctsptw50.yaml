# pctsptw with 50 customers: the paper's split sizes (128K / 10K / 10K, CF from the test split).
# Routes by PyVRP: the best of 10 searches of 50 iterations from consecutive seeds (its prize model
# needs the full neighbourhood; one search of 500 lay 1.23 % above PyVRP at 5,000 iterations on 16
# instances, the restarts 0.13 %: bench/pctsptw_audit.py --only routes);
# labels by LKH on each step's contracted residual (TSPTW by PyVRP), audited against exact
# labels on 1 % of every shard (the job fails below 99.5 %). bench/dataset_cost.py measures them.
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
    iterations: 50
    restarts: 10
annotator: lkh
annotator_options:
  contract_prefix: true
audit:
  annotator: exact
  fraction: 0.01
  min_routes: 200
  min_agreement: 0.995
counterfactual:
  skipping: keep
shard_size: 100
output: data/pctsptw50
