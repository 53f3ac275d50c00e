# Ablation EC^-enc: a 2-layer MLP per node instead of the Transformer node encoder (row EC-enc_scbce).
name: ec_minus_enc_scbce
model:
  node_encoder: mlp
  encoder_mlp_layers: 2
loss:
  name: scbce
output: runs/ec_minus_enc_scbce
