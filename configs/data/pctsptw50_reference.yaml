# pctsptw with 50 customers, labelled by the reference code's rule (pctsptw_compared: pctsp), to compare with
# the paper's PCTSPTW-50 task; rex's own rule is configs/data/pctsptw50.yaml. 32K training instances;
# seed 97234 = 1234 + 96000 makes val and test the very instances (and routes) of pctsptw50.yaml's,
# so the two rules are scored on the same routes; training instances are pctsptw50's last 32K.
# Routes (the same routes: restarts included) and labels as pctsptw50.yaml, except the labels' PCTSP: the best of 20 PyVRP searches of
# 10 iterations from consecutive seeds (99.04 % agreement with exact labels on 12 routes
# against 97.12 % for one search of 200: bench/pctsptw_audit.py --only pctsp).
# Its audit gate stands at 98 %, under the 99.5 % goal the card measures it against (audit.goal_note).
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
  min_agreement: 0.98
  goal: 0.995
  goal_note: >-
    the labels' PCTSP is heuristic (the best of 20 PyVRP searches) and at 39 to 49 free
    customers it stops above the exact PCTSP on some steps: its labels agreed with exact ones
    on 98.57 % and 99.04 % of the edges of 8 and 12 routes, and more searches, iterations or
    a warm start did not move that (docs/dataset-settings.md, "PCTSPTW-50 and its audit"); an
    exact PCTSP at 50 customers within milliseconds is the next lever
counterfactual:
  skipping: keep
shard_size: 100
output: data/pctsptw50_reference
