# The N = 20 EC_ce rows short of the paper (TSPTW 93.2 against 94.5, PCTSP 88.8 against 90.2,
# both with training macro-F1 above validation), retrained on 128K instances with the paper's
# model (causal decoder) and one regulariser each; the plain paper recipe's row stays in
# results/table1/<problem>20/. And EC_ce on 128K training instances of the paper's PCTSPTW-20
# task (the reference code's label rule; seed 1234 makes its instances and routes pctsptw20's, so
# its val and test are those of pctsptw20_reference), with its annotator rows (500 routes per split).
# Every candidate is early-stopped on validation macro-F1 (each record keeps the curve); pick
# the recipe on validation, the test figure is the table's, computed once.
#   python jobs/experiment.py --config configs/experiments/n20-regularised.yaml   # rerun to resume
name: n20-regularised
runs: runs/experiments
train_overrides:
- trainer.max_epochs=100
- trainer.threads=1
- trainer.early_stop_patience=5
- trainer.early_stop_min_delta=0.001
- optim.schedule=plateau
- optim.plateau_patience=1
datasets:
  tsptw20:
    config: configs/data/tsptw20.yaml
  pctsp20:
    config: configs/data/pctsp20.yaml
  pctsptw20_reference_128k:
    config: configs/data/pctsptw20_reference.yaml
    overrides: [splits.train=128000, seed=1234, output=data/pctsptw20_reference_128k]
variants:
  ec_ce:
    model: configs/model/ec_ce.yaml
  ec_ce+dihedral:
    model: configs/model/ec_ce.yaml
    overrides: [data.augment=dihedral]
  ec_ce+dropout0.1:
    model: configs/model/ec_ce.yaml
    overrides: [model.dropout=0.1]
  ec_ce+weight_decay0.01:
    model: configs/model/ec_ce.yaml
    overrides: [optim.weight_decay=0.01]
  ec_ce+label_smoothing0.1:
    model: configs/model/ec_ce.yaml
    overrides: [loss.label_smoothing=0.1]
  ec_ce+average5:
    model: configs/model/ec_ce.yaml
    overrides: [trainer.average_top_k=5]
tables:
  tsptw20_regularised:
    dataset: tsptw20
    out: results/table1/tsptw20_regularised
    variants: [ec_ce+dihedral, ec_ce+dropout0.1, ec_ce+weight_decay0.01, ec_ce+label_smoothing0.1, ec_ce+average5]
    baselines: []
  pctsp20_regularised:
    dataset: pctsp20
    out: results/table1/pctsp20_regularised
    variants: [ec_ce+dihedral, ec_ce+dropout0.1, ec_ce+weight_decay0.01, ec_ce+label_smoothing0.1, ec_ce+average5]
    baselines: []
  pctsptw20_reference_128k:
    dataset: pctsptw20_reference_128k
    out: results/table1/pctsptw20_reference_128k
    variants: [ec_ce]
    baselines: [lkh, exact, ortools, concorde]
    baseline_limit: 500
    ship: [ec_ce]
