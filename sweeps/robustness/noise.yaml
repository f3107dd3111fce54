# Robustness to position noise (docs/robustness.md): each UAV's own GPS fix, which it acts on
# and broadcasts, carries white noise of this deviation on each axis; links otherwise perfect.
name: robustness-noise
scenarios: [../../scenarios/paper/case1.yaml, ../../scenarios/paper/case2.yaml]
laws: [normal, proposed, olfati-saber+olfati-saber-beta]
seeds: 20
set: {comms.gps.noise: 0}
grid:
  comms.gps.noise: [0, 0.5, 1, 2, 3.5, 5]
