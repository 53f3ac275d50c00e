# The reference code's TSPTW-20: 20 nodes in all, i.e. 19 customers and the depot (its
# num_nodes counts the depot for TSPTW only), where rex's tsptw20.yaml has 20 customers.
# 32K training instances (the size Table 1's variants train on), to measure what the one customer
# more is worth: EC_cbce on it against EC_cbce on tsptw20's first 32K. Routes, labels and audit
# as tsptw20.yaml.
problem: tsptw
customers: 19
splits:
  train: 32000
  val: 10000
  test: 10000
  cf: 10000
seed: 391234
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
output: data/tsptw20_reference
