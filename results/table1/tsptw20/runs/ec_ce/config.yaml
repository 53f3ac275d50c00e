name: ec_ce
model:
  hidden: 128
  heads: 8
  layers: 2
  feedforward: 128
  dropout: 0.0
  node_encoder: transformer
  decoder: transformer
  encoder_mlp_layers: 2
  decoder_mlp_layers: 3
  join_vehicles: true
  decoder_causal: true
  positional_encoding: none
loss:
  name: ce
  beta: 0.99
  scbce_form: paper
  label_smoothing: 0.0
optim:
  lr: 0.001
  batch_size: 256
  schedule: plateau
  plateau_factor: 0.3
  plateau_patience: 1
  plateau_threshold: 0.001
  min_lr: 1.0e-05
  weight_decay: 0.0
trainer:
  max_epochs: 100
  accelerator: auto
  devices: 1
  precision: 32-true
  log_every_n_steps: 20
  threads: 1
  early_stop_patience: 5
  early_stop_min_delta: 0.001
  average_top_k: 0
  checkpoint_minutes: null
data:
  train_limit: null
  val_limit: null
  test_limit: null
  num_workers: 0
  cache: true
  augment: none
tracking:
  uri: null
  experiment: rex
  registered_model: null
  parent_run_id: e9108c231a2a4e238dd504d1cebb7e32
seed: 1234
output: runs/experiments/table1-n20/tsptw20/ec_ce
