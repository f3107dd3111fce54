# Robustness to latency (docs/robustness.md): links at 10 Hz, every message late by the same
# delay, a neighbour kept 1.6 s on its last message (longer than the longest delay and a period).
name: robustness-delay
scenarios: [../../scenarios/paper/case1.yaml, ../../scenarios/paper/case2.yaml]
laws: [normal, proposed, olfati-saber+olfati-saber-beta]
seeds: 20
set: {comms.period: 0.1, comms.timeout: 1.6}
grid:
  comms.delay: [0, 0.1, 0.25, 0.5, 0.75, 1.0]
