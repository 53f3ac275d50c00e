# pctsptw with 20 customers, labelled by the reference code's rule (pctsptw_compared: pctsp: after
# the TSP, a PCTSP over the time-reachable nodes with the windows removed), to compare
# with the paper's PCTSPTW figures, which that code made; rex's own rule (the paper's text: TSPTW)
# is configs/data/pctsptw20.yaml. 32K training instances (the size Table 1's variants train on); seed
# 97234 = 1234 + 96000 makes val and test the very instances (and routes) of pctsptw20.yaml's, so
# the two rules are scored on the same routes; training instances are pctsptw20's last 32K. Routes
# as pctsptw20.yaml; labels by LKH (TSP) and PyVRP (PCTSP, 200 iterations, the minimum prize
# exact), audited against exact labels (PCTSP by Held-Karp up to 12 free customers, CP-SAT above).
problem: pctsptw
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
pctsptw_compared: pctsp
audit:
  annotator: exact
  fraction: 0.01
  min_routes: 200
  min_agreement: 0.995
counterfactual:
  skipping: keep
shard_size: 250
output: data/pctsptw20_reference
