# EC with the step-wise class-balanced cross-entropy of the paper's eq. 5 (row EC_scbce).
name: ec_scbce
loss:
  name: scbce
  beta: 0.99
  scbce_form: paper
output: runs/ec_scbce
