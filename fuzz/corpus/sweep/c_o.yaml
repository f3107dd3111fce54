# The improved APF's gain c_o (the paper gives no value, docs/model.md §4) against the basic
# APF, on both paper cases, over 20 seeds: `wingflock sweep sweeps/c_o.yaml`.
name: c_o
scenarios: [../scenarios/paper/case1.yaml, ../scenarios/paper/case2.yaml]   # relative to this file
laws: [proposed, altitude-consensus+apf]
seeds: 20
grid:
  control.lm_apf.c_o: [0.25, 1, 4, 16]
