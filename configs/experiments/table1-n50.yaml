# Table 1 at N = 50: the paper's other half, declared as one experiment. Each dataset is made
# (or resumed) in turn: TSPTW-50 and CVRP-50 first, the PCTSPTW-50 sets last (their labels are
# measured below the audit's 99.5 % goal, so their gates stand lower, at 96 and 98 %, and their
# cards say the goal was missed and why: audit.goal_note in their dataset configs).
# Once one is complete, EC_ce and EC_scbce train on its 128K training instances and the
# variants on the first 32K while the next dataset is made, two at a time on two cores (one
# CPU thread each), early-stopped on validation macro-F1; then each table scores the runs and
# the LKH, exact and OR-Tools annotators (500 routes per split) and is written beside the
# paper's N = 50 column, and EC_ce and EC_scbce are shipped into models/<table>/.
#   python jobs/experiment.py --config configs/experiments/table1-n50.yaml   # rerun to resume
# The reference-rule tables (cvrp50_reference, pctsptw50_reference) are the paper's task for
# CVRP and PCTSPTW: their main row, EC_ce, trains on their 32K training instances.
# The sizes table scores each problem's N = 50 EC_ce on 1,000 routes of 100 customers (a test
# split made with the N = 50 recipe at 100; its exact audit covers 10 routes, since one exact
# N = 100 label audit costs minutes) and the shipped N = 20 EC_ce on the first 1,000 routes of the
# N = 50 test split beside the N = 50 EC_ce; it goes into results/table1/README.md. The N = 100
# sets use seeds of their own (seed=5000000), so they share no instance seed with the N = 50 sets.
name: table1-n50
runs: runs/experiments
cards: results/datasets  # each card, class-ratio figure and manifest summary, once made
# one training beside each dataset job: the next dataset keeps a core while the last one's
# rows train (the others start as trainings finish and datasets complete)
trainings_beside_datasets: 1
train_overrides:
- trainer.max_epochs=100
- trainer.threads=1
- trainer.early_stop_patience=5
- trainer.early_stop_min_delta=0.001
- optim.schedule=plateau
- optim.plateau_patience=1
- trainer.checkpoint_minutes=5  # an epoch of 128K N = 50 routes is 16-36 min: a kill costs <= 5
datasets:
  tsptw50:
    config: configs/data/tsptw50.yaml
  cvrp50:
    config: configs/data/cvrp50.yaml
  pctsp50:
    config: configs/data/pctsp50.yaml
  cvrp50_reference:
    config: configs/data/cvrp50_reference.yaml
  tsptw100_test:  # the N = 50 recipe at 100 customers: 1,000 test routes for the sizes table
    config: configs/data/tsptw50.yaml
    overrides: [customers=100, splits.train=0, splits.val=0, splits.test=1000, splits.cf=0,
                seed=5000000, audit.min_routes=10, output=data/tsptw100_test]
  cvrp100_test:  # the N = 50 recipe at 100 customers: 1,000 test routes for the sizes table
    config: configs/data/cvrp50.yaml
    overrides: [customers=100, splits.train=0, splits.val=0, splits.test=1000, splits.cf=0,
                seed=5000000, audit.min_routes=10, output=data/cvrp100_test]
  pctsp100_test:  # the N = 50 recipe at 100 customers: 1,000 test routes for the sizes table
    config: configs/data/pctsp50.yaml
    overrides: [customers=100, splits.train=0, splits.val=0, splits.test=1000, splits.cf=0,
                seed=5000000, audit.min_routes=10, output=data/pctsp100_test]
  pctsptw50:
    config: configs/data/pctsptw50.yaml
  pctsptw50_reference:
    config: configs/data/pctsptw50_reference.yaml
  pctsptw100_test:  # the N = 50 recipe at 100 customers: 1,000 test routes for the sizes table
    config: configs/data/pctsptw50.yaml
    overrides: [customers=100, splits.train=0, splits.val=0, splits.test=1000, splits.cf=0,
                seed=5000000, audit.min_routes=10, output=data/pctsptw100_test]
variants:
  ec_ce:
    model: configs/model/ec_ce.yaml
  ec_scbce:
    model: configs/model/ec_scbce.yaml
  ec_cbce:
    model: configs/model/ec_cbce.yaml
  ec_minus_enc_scbce:
    model: configs/model/ec_minus_enc_scbce.yaml
  ec_minus_dec_cbce:
    model: configs/model/ec_minus_dec_cbce.yaml
tables:
  tsptw50:
    ship: [ec_ce, ec_scbce]
    dataset: tsptw50
    out: results/table1/tsptw50
    variants:
    - ec_ce
    - ec_scbce
    - ec_cbce
    - ec_minus_enc_scbce
    - ec_minus_dec_cbce
    baselines:
    - lkh
    - exact
    - ortools
    - concorde
    baseline_limit: 500
    variant_overrides:
      ec_cbce:
      - data.train_limit=32000
      ec_minus_enc_scbce:
      - data.train_limit=32000
      ec_minus_dec_cbce:
      - data.train_limit=32000
  pctsp50:
    ship: [ec_ce, ec_scbce]
    dataset: pctsp50
    out: results/table1/pctsp50
    variants:
    - ec_ce
    - ec_scbce
    - ec_cbce
    - ec_minus_enc_scbce
    - ec_minus_dec_cbce
    baselines:
    - lkh
    - exact
    - ortools
    - concorde
    baseline_limit: 500
    variant_overrides:
      ec_cbce:
      - data.train_limit=32000
      ec_minus_enc_scbce:
      - data.train_limit=32000
      ec_minus_dec_cbce:
      - data.train_limit=32000
  pctsptw50:
    ship: [ec_ce, ec_scbce]
    dataset: pctsptw50
    out: results/table1/pctsptw50
    variants:
    - ec_ce
    - ec_scbce
    - ec_cbce
    - ec_minus_enc_scbce
    - ec_minus_dec_cbce
    baselines:
    - lkh
    - exact
    - ortools
    - concorde
    baseline_limit: 500
    variant_overrides:
      ec_cbce:
      - data.train_limit=32000
      ec_minus_enc_scbce:
      - data.train_limit=32000
      ec_minus_dec_cbce:
      - data.train_limit=32000
  cvrp50:
    ship: [ec_ce, ec_scbce]
    dataset: cvrp50
    out: results/table1/cvrp50
    variants:
    - ec_ce
    - ec_scbce
    - ec_cbce
    - ec_minus_enc_scbce
    - ec_minus_dec_cbce
    baselines:
    - lkh
    - exact
    - ortools
    - concorde
    baseline_limit: 500
    variant_overrides:
      ec_cbce:
      - data.train_limit=32000
      ec_minus_enc_scbce:
      - data.train_limit=32000
      ec_minus_dec_cbce:
      - data.train_limit=32000
    train_overrides:
    - optim.batch_size=512
    - optim.lr=1e-4
  cvrp50_reference:
    ship: [ec_ce]
    dataset: cvrp50_reference
    out: results/table1/cvrp50_reference
    variants:
    - ec_ce
    baselines:
    - lkh
    - exact
    - ortools
    - concorde
    baseline_limit: 500
    train_overrides:
    - optim.batch_size=512
    - optim.lr=1e-4
  pctsptw50_reference:
    ship: [ec_ce]
    dataset: pctsptw50_reference
    out: results/table1/pctsptw50_reference
    variants:
    - ec_ce
    baselines:
    - lkh
    - exact
    - ortools
    - concorde
    baseline_limit: 500
sizes:
  out: results/table1/sizes
  readme: results/table1/README.md
  rows:
    tsptw50_on_100:
      classifier: tsptw50/ec_ce
      dataset: tsptw100_test
    tsptw20_on_50:
      classifier: shipped:tsptw20/ec_ce
      dataset: tsptw50
      beside: tsptw50/ec_ce
    tsptw20_on_100:  # five times the size it was trained on, beside tsptw50_on_100
      classifier: shipped:tsptw20/ec_ce
      dataset: tsptw100_test
    pctsp50_on_100:
      classifier: pctsp50/ec_ce
      dataset: pctsp100_test
    pctsp20_on_50:
      classifier: shipped:pctsp20/ec_ce
      dataset: pctsp50
      beside: pctsp50/ec_ce
    pctsptw50_on_100:
      classifier: pctsptw50/ec_ce
      dataset: pctsptw100_test
    pctsptw20_on_50:
      classifier: shipped:pctsptw20/ec_ce
      dataset: pctsptw50
      beside: pctsptw50/ec_ce
    cvrp50_on_100:
      classifier: cvrp50/ec_ce
      dataset: cvrp100_test
    cvrp20_on_50:
      classifier: shipped:cvrp20/ec_ce
      dataset: cvrp50
      beside: cvrp50/ec_ce
