# EC with plain cross-entropy (paper Table 1, row EC_ce).
name: ec_ce
loss:
  name: ce
output: runs/ec_ce
