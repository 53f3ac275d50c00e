# EC with class-balanced cross-entropy over the batch (row EC_cbce).
name: ec_cbce
loss:
  name: cbce
  beta: 0.99
output: runs/ec_cbce
