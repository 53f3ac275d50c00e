# cvrp with 50 customers, labelled by the reference code's rule (cvrp_kept: reference), to compare with
# the paper's CVRP-50 task; rex's own rule is configs/data/cvrp50.yaml. 32K training instances;
# seed 97234 = 1234 + 96000 makes val and test the very instances (and routes) of cvrp50.yaml's,
# so the two rules are scored on the same routes; training instances are cvrp50's last 32K.
# Routes and labels as cvrp50.yaml.
problem: cvrp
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
    iterations: 500
    neighbours: 20
annotator: lkh
cvrp_kept: reference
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
output: data/cvrp50_reference
