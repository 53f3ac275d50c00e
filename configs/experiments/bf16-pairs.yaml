# Does bf16 autocast cost a classifier macro-F1, or is TSPTW-20's one pair (EC_cbce on 32K:
# validation 91.45 % in fp32, 91.19 % in bf16, results/table1/tsptw20/runs/) seed noise?
# Two more pairs of the same recipe, each pair sharing its seed (weights, batch order), so the
# fp32 rows' spread across seeds measures the noise the bf16 difference is read against. On a
# CPU with native bf16 a bf16 step is 1.75-1.95x an fp32 one (docs/training.md): the N = 50
# trainings could take bf16 if it costs nothing. The choice reads validation figures only.
#   python jobs/experiment.py --config configs/experiments/bf16-pairs.yaml   # rerun to resume
name: bf16-pairs
runs: runs/experiments
train_overrides:
- trainer.max_epochs=100
- trainer.threads=1
- trainer.early_stop_patience=5
- trainer.early_stop_min_delta=0.001
- optim.schedule=plateau
- optim.plateau_patience=1
- data.train_limit=32000
datasets:
  tsptw20:
    config: configs/data/tsptw20.yaml
variants:
  ec_cbce+seed1235:
    model: configs/model/ec_cbce.yaml
    overrides: [seed=1235]
  ec_cbce+bf16+seed1235:
    model: configs/model/ec_cbce.yaml
    overrides: [seed=1235, trainer.precision=bf16-mixed]
  ec_cbce+seed1236:
    model: configs/model/ec_cbce.yaml
    overrides: [seed=1236]
  ec_cbce+bf16+seed1236:
    model: configs/model/ec_cbce.yaml
    overrides: [seed=1236, trainer.precision=bf16-mixed]
tables:
  tsptw20_bf16_pairs:
    dataset: tsptw20
    out: results/table1/tsptw20_bf16_pairs
    variants: [ec_cbce+seed1235, ec_cbce+bf16+seed1235, ec_cbce+seed1236, ec_cbce+bf16+seed1236]
    baselines: []
