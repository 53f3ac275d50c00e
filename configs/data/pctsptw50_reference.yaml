# pctsptw with 50 customers, labelled by the reference code's rule (pctsptw_compared: pctsp), to compare with
# the paper's PCTSPTW-50 task; rex's own rule is configs/data/pctsptw50.yaml. 32K training instances;
# seed 97234 = 1234 + 96000 makes val and test the very instances (and routes) of pctsptw50.yaml's,
# so the two rules are scored on the same routes; training instances are pctsptw50's last 32K.
# Routes (the same routes: restarts included) and labels as pctsptw50.yaml, except the labels' PCTSP: the best of 20 PyVRP searches of
# 10 iterations from consecutive seeds (99.04 % agreement with exact labels on 12 routes
# against 97.12 % for one search of 200: bench/pctsptw_audit.py --only pctsp).
problem: pctsptw
customers: 50
splits:
  train: 32000
  val: 10000
  test: 10000
  cf: 10000
seed: 97234
route_solver:
  name: pyvrp
  options:
    iterations: 50
    restarts: 10
annotator: lkh
pctsptw_compared: pctsp
annotator_options:
  contract_prefix: true
  pctsp_solver:
    iterations: 10
    restarts: 20
audit:
  annotator: exact
  fraction: 0.01
  min_routes: 200
  min_agreement: 0.995
counterfactual:
  skipping: keep
shard_size: 100
output: data/pctsptw50_reference
