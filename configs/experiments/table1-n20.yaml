# Table 1 at N = 20: every committed table of results/table1/*20*/, declared as one experiment.
# Every row's run record is committed (results/table1/<table>/runs/), so the job rebuilds the
# tables from the records without the datasets or any training; a variant whose record is
# removed is trained again (on its dataset, made or resumed first) and scored.
#   python jobs/experiment.py --config configs/experiments/table1-n20.yaml
name: table1-n20
runs: runs/experiments
cards: results/datasets  # each card, class-ratio figure and manifest summary, once made
train_overrides:
- trainer.max_epochs=100
- trainer.threads=1
- trainer.early_stop_patience=5
- trainer.early_stop_min_delta=0.001
- optim.schedule=plateau
- optim.plateau_patience=1
datasets:
  cvrp20:
    config: configs/data/cvrp20.yaml
  cvrp20_reference:
    config: configs/data/cvrp20_reference.yaml
  pctsp20:
    config: configs/data/pctsp20.yaml
  pctsptw20:
    config: configs/data/pctsptw20.yaml
  pctsptw20_reference:
    config: configs/data/pctsptw20_reference.yaml
  tsptw20:
    config: configs/data/tsptw20.yaml
  tsptw20_reference:
    config: configs/data/tsptw20_reference.yaml
variants:
  ec_cbce:
    model: configs/model/ec_cbce.yaml
    overrides: []
  ec_ce:
    model: configs/model/ec_ce.yaml
    overrides: []
  ec_minus_dec_cbce:
    model: configs/model/ec_minus_dec_cbce.yaml
    overrides: []
  ec_minus_enc_scbce:
    model: configs/model/ec_minus_enc_scbce.yaml
    overrides: []
  ec_scbce:
    model: configs/model/ec_scbce.yaml
    overrides: []
  ec_scbce+reference_form:
    model: configs/model/ec_scbce.yaml
    overrides:
    - loss.scbce_form=reference
  ec_cbce+bf16:
    model: configs/model/ec_cbce.yaml
    overrides:
    - trainer.precision=bf16-mixed
  ec_cbce+dihedral:
    model: configs/model/ec_cbce.yaml
    overrides:
    - data.augment=dihedral
  ec_ce+whole_route+dihedral:
    model: configs/model/ec_ce.yaml
    overrides:
    - model.decoder_causal=false
    - data.augment=dihedral
  ec_minus_enc_scbce+whole_route:
    model: configs/model/ec_minus_enc_scbce.yaml
    overrides:
    - model.decoder_causal=false
  ec_cbce+sincos+bf16:
    model: configs/model/ec_cbce.yaml
    overrides:
    - model.positional_encoding=sincos
    - trainer.precision=bf16-mixed
tables:
  cvrp20:
    ship: [ec_ce, ec_scbce]
    dataset: cvrp20
    out: results/table1/cvrp20
    variants:
    - ec_cbce
    - ec_ce
    - ec_minus_dec_cbce
    - ec_minus_enc_scbce
    - ec_scbce
    baselines:
    - lkh
    - exact
    - ortools
    - concorde
    reuse_annotators: results/table1/cvrp20-baselines/evaluation
    variant_overrides:
      ec_cbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
      ec_ce:
      - trainer.precision=bf16-mixed
      ec_minus_dec_cbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
      ec_minus_enc_scbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
      ec_scbce:
      - trainer.precision=bf16-mixed
  cvrp20-baselines:
    dataset: cvrp20
    out: results/table1/cvrp20-baselines
    variants: []
    baselines:
    - lkh
    - exact
    - ortools
  cvrp20_reference:
    dataset: cvrp20_reference
    out: results/table1/cvrp20_reference
    variants:
    - ec_cbce
    baselines:
    - lkh
    - exact
    - ortools
    - concorde
    reuse_annotators: results/table1/cvrp20_reference-baselines/evaluation
    variant_overrides:
      ec_cbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
  cvrp20_reference-baselines:
    dataset: cvrp20_reference
    out: results/table1/cvrp20_reference-baselines
    variants: []
    baselines:
    - lkh
    - exact
    - ortools
  cvrp20_scbce_forms:
    dataset: cvrp20
    out: results/table1/cvrp20_scbce_forms
    variants:
    - ec_scbce
    - ec_scbce+reference_form
    baselines: []
    variant_overrides:
      ec_scbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
      ec_scbce+reference_form:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
  pctsp20:
    ship: [ec_ce, ec_scbce]
    dataset: pctsp20
    out: results/table1/pctsp20
    variants:
    - ec_cbce
    - ec_ce
    - ec_minus_dec_cbce
    - ec_minus_enc_scbce
    - ec_scbce
    baselines:
    - lkh
    - exact
    - ortools
    - concorde
    reuse_annotators: results/table1/pctsp20-baselines/evaluation
    variant_overrides:
      ec_cbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
      ec_ce:
      - trainer.precision=bf16-mixed
      ec_minus_dec_cbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
      ec_minus_enc_scbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
      ec_scbce:
      - trainer.precision=bf16-mixed
  pctsp20-baselines:
    dataset: pctsp20
    out: results/table1/pctsp20-baselines
    variants: []
    baselines:
    - lkh
    - exact
    - ortools
  pctsp20_scbce_forms:
    dataset: pctsp20
    out: results/table1/pctsp20_scbce_forms
    variants:
    - ec_scbce
    - ec_scbce+reference_form
    baselines: []
    variant_overrides:
      ec_scbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
      ec_scbce+reference_form:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
  pctsptw20:
    ship: [ec_ce, ec_scbce]
    dataset: pctsptw20
    out: results/table1/pctsptw20
    variants:
    - ec_cbce
    - ec_ce
    - ec_minus_dec_cbce
    - ec_minus_enc_scbce
    - ec_scbce
    - ec_scbce+reference_form
    baselines:
    - lkh
    - exact
    - ortools
    - concorde
    reuse_annotators: results/table1/pctsptw20-baselines/evaluation
    variant_overrides:
      ec_cbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
      ec_ce:
      - trainer.precision=bf16-mixed
      ec_minus_dec_cbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
      ec_minus_enc_scbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
  pctsptw20-baselines:
    dataset: pctsptw20
    out: results/table1/pctsptw20-baselines
    variants: []
    baselines:
    - lkh
    - exact
    - ortools
  pctsptw20_reference:
    dataset: pctsptw20_reference
    out: results/table1/pctsptw20_reference
    variants:
    - ec_cbce
    baselines: []
    variant_overrides:
      ec_cbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
  pctsptw20_scbce_forms:
    dataset: pctsptw20
    out: results/table1/pctsptw20_scbce_forms
    variants:
    - ec_scbce
    - ec_scbce+reference_form
    baselines: []
    variant_overrides:
      ec_scbce:
      - data.train_limit=16000
      - trainer.precision=bf16-mixed
      ec_scbce+reference_form:
      - data.train_limit=16000
      - trainer.precision=bf16-mixed
  tsptw20:
    ship: [ec_ce, ec_scbce]
    dataset: tsptw20
    out: results/table1/tsptw20
    variants:
    - ec_cbce+bf16
    - ec_cbce+dihedral
    - ec_cbce
    - ec_ce+whole_route+dihedral
    - ec_ce
    - ec_minus_dec_cbce
    - ec_minus_enc_scbce+whole_route
    - ec_minus_enc_scbce
    - ec_scbce
    - ec_cbce+sincos+bf16
    baselines:
    - lkh
    - exact
    - ortools
    - concorde
    reuse_annotators: results/table1/tsptw20-baselines/evaluation
    variant_overrides:
      ec_cbce+bf16:
      - data.train_limit=32000
      ec_cbce+dihedral:
      - data.train_limit=32000
      ec_cbce:
      - data.train_limit=32000
      ec_minus_dec_cbce:
      - data.train_limit=32000
      ec_minus_enc_scbce+whole_route:
      - data.train_limit=32000
      ec_minus_enc_scbce:
      - data.train_limit=32000
      ec_cbce+sincos+bf16:
      - data.train_limit=32000
  tsptw20-baselines:
    dataset: tsptw20
    out: results/table1/tsptw20-baselines
    variants: []
    baselines:
    - lkh
    - exact
    - ortools
    - concorde
  tsptw20_reference:
    dataset: tsptw20_reference
    out: results/table1/tsptw20_reference
    variants:
    - ec_cbce
    baselines: []
    variant_overrides:
      ec_cbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
  tsptw20_scbce_forms:
    dataset: tsptw20
    out: results/table1/tsptw20_scbce_forms
    variants:
    - ec_scbce
    - ec_scbce+reference_form
    baselines: []
    variant_overrides:
      ec_scbce:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
      ec_scbce+reference_form:
      - data.train_limit=32000
      - trainer.precision=bf16-mixed
