# Table 1 at N = 50: the paper's other half, declared as one experiment. Each dataset is made
# (or resumed) in turn, TSPTW-50 and CVRP-50 first; once one is complete, EC_ce and EC_scbce train
# on its 128K training instances and the variants on the first 32K while the next dataset is
# made, two at a time on two cores (one CPU thread each), early-stopped
# on validation macro-F1; then each table scores the runs and the LKH, exact and OR-Tools
# annotators (500 routes per split) and is written beside the paper's N = 50 column.
#   python jobs/experiment.py --config configs/experiments/table1-n50.yaml   # rerun to resume
# The reference-rule tables (cvrp50_reference, pctsptw50_reference) are the paper's task for
# CVRP and PCTSPTW: their main row, EC_ce, trains on their 32K training instances.
name: table1-n50
runs: runs/experiments
train_overrides:
- trainer.max_epochs=100
- trainer.threads=1
- trainer.early_stop_patience=5
- trainer.early_stop_min_delta=0.001
- optim.schedule=plateau
- optim.plateau_patience=1
datasets:
  tsptw50:
    config: configs/data/tsptw50.yaml
  cvrp50:
    config: configs/data/cvrp50.yaml
  pctsp50:
    config: configs/data/pctsp50.yaml
  pctsptw50:
    config: configs/data/pctsptw50.yaml
  cvrp50_reference:
    config: configs/data/cvrp50_reference.yaml
  pctsptw50_reference:
    config: configs/data/pctsptw50_reference.yaml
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
