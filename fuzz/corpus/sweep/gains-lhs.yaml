# A Latin-hypercube sample of the paper's method's horizontal gains (Table 2's c_q and c_p),
# 10 seeds a point: `wingflock sweep sweeps/gains-lhs.yaml`.
name: gains-lhs
scenarios: [../scenarios/paper/case1.yaml]
laws: [proposed]
seeds: 10
sample:
  method: latin-hypercube
  count: 16
  seed: 1
  box:
    control.altitude_consensus.c_q: [1.0, 8.0]
    control.altitude_consensus.c_p: [0.5, 2.0]
