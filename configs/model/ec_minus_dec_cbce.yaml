# Ablation EC^-dec: every edge classified on its own by a 3-hidden-layer MLP (row EC-dec_cbce).
name: ec_minus_dec_cbce
model:
  decoder: mlp
  decoder_mlp_layers: 3
loss:
  name: cbce
output: runs/ec_minus_dec_cbce
