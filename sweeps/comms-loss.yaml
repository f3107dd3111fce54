# The paper's two methods against message loss (docs/conditions.md): each message lost
# independently, links every 0.1 s (the paper's 40 Hz step is 0.025 s) and 0.05 s late, a
# neighbour kept for 0.5 s on its last message; both paper cases, 20 seeds:
# `wingflock sweep sweeps/comms-loss.yaml`.
name: comms-loss
scenarios: [../scenarios/paper/case1.yaml, ../scenarios/paper/case2.yaml]   # relative to this file
laws: [normal, proposed]
seeds: 20
set: {comms.period: 0.1, comms.delay: 0.05, comms.timeout: 0.5}
grid:
  comms.loss: [0, 0.3, 0.6, 0.9]
