# pctsptw with 50 customers: the paper's split sizes (128K / 10K / 10K, CF from the test split).
# Routes by PyVRP: the best of 10 searches of 50 iterations from consecutive seeds (its prize model
# needs the full neighbourhood; one search of 500 lay 1.23 % above PyVRP at 5,000 iterations on 16
# instances, the restarts 0.13 %: bench/pctsptw_audit.py --only routes);
# labels by LKH on each step's contracted residual (TSPTW by PyVRP), audited against exact
# labels on 1 % of every shard: the job fails below 96 %, under the 99.5 % goal the card measures it
# against (audit.goal_note says why). bench/dataset_cost.py measures them.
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
  min_agreement: 0.96
  goal: 0.995
  goal_note: >-
    above 12 free customers the compared TSPTW is solved by PyVRP on both sides of the audit,
    and the audit's reference is not exact there (a step has a median of 34 free customers);
    two heuristic TSPTW answers disagree on 2 to 7 % of the edges, and the labels agreed with
    the audit on 97.62 % of 8 routes' edges (docs/dataset-settings.md, "PCTSPTW-50 and its
    audit"); an exact TSPTW for 25 to 50 free customers is the next lever
counterfactual:
  skipping: keep
shard_size: 100
output: data/pctsptw50
