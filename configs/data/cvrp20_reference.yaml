# cvrp with 20 customers, labelled by the reference code's CVRP kept set (cvrp_kept: reference:
# the customers other vehicles served stay in the compared TSP when they fit the load), to compare
# with the paper's CVRP task; rex's own rule is configs/data/cvrp20.yaml. 32K training instances
# (the size Table 1's variants train on); seed 97234 = 1234 + 96000 makes val and test the very
# instances (and routes) of cvrp20.yaml's val and test, so the two label rules are scored on
# the same routes; training instances are cvrp20's last 32K. Routes and labels as cvrp20.yaml.
problem: cvrp
customers: 20
splits:
  train: 32000
  val: 10000
  test: 10000
  cf: 10000
seed: 97234
route_solver:
  name: pyvrp
  options:
    iterations: 100
annotator: lkh
cvrp_kept: reference
audit:
  annotator: exact
  fraction: 0.01
  min_routes: 200
  min_agreement: 0.995
counterfactual:
  skipping: keep
shard_size: 250
output: data/cvrp20_reference
