# A tiny experiment: one TSPTW-8 dataset, two variants trained side by side for three epochs,
# one table with the LKH and exact annotators, EC_ce shipped (into runs/experiments/tiny/models)
# and scored on routes of 12 customers (a test split made with the same recipe at 12).
# Minutes on 2 cores; the tests run it end to end.
name: tiny
runs: runs/experiments
models: runs/experiments/tiny/models
cards: runs/experiments/tiny/cards
tracking:
  experiment: rex-tiny
train_overrides:
  - trainer.max_epochs=3
  - trainer.threads=1
  - model.hidden=16
  - model.heads=2
  - model.feedforward=16
  - optim.batch_size=8
datasets:
  tsptw8:
    config: configs/data/tsptw20.yaml
    overrides:
      - customers=8
      - splits.train=48
      - splits.val=12
      - splits.test=12
      - splits.cf=6
      - shard_size=12
      - route_solver.options.iterations=30
      - audit.min_routes=4
      - output=data/experiments/tiny/tsptw8
  tsptw12:
    config: configs/data/tsptw20.yaml
    overrides:
      - customers=12
      - splits.train=0
      - splits.val=0
      - splits.test=6
      - splits.cf=0
      - shard_size=6
      - route_solver.options.iterations=30
      - audit.min_routes=2
      - output=data/experiments/tiny/tsptw12
variants:
  ec_ce:
    model: configs/model/ec_ce.yaml
  ec_scbce:
    model: configs/model/ec_scbce.yaml
tables:
  tsptw8:
    dataset: tsptw8
    variants: [ec_ce, ec_scbce]
    baselines: [lkh, exact]
    baseline_limit: 12
    out: runs/experiments/tiny/table1/tsptw8
    ship: [ec_ce]
sizes:
  out: runs/experiments/tiny/sizes
  rows:
    ec_ce_on_12:
      classifier: tsptw8/ec_ce
      dataset: tsptw12
      limit: 6
