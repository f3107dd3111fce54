# Robustness to message loss (docs/robustness.md): links at 10 Hz, a neighbour kept 0.5 s on
# its last message, each message lost independently. Run by scripts/robustness.
name: robustness-loss
scenarios: [../../scenarios/paper/case1.yaml, ../../scenarios/paper/case2.yaml]
laws: [normal, proposed, olfati-saber+olfati-saber-beta]
seeds: 20
set: {comms.period: 0.1, comms.timeout: 0.5}
grid:
  comms.loss: [0, 0.2, 0.4, 0.6, 0.8, 0.9]
