# Robustness to UAVs falling silent (docs/robustness.md): each UAV, after an exponential time
# of this rate, sends nothing more but keeps flying and hearing the others; links otherwise
# perfect. Over the 80 s of a paper run a rate of 0.01 / s silences 55 % of the swarm.
name: robustness-failures
scenarios: [../../scenarios/paper/case1.yaml, ../../scenarios/paper/case2.yaml]
laws: [normal, proposed, olfati-saber+olfati-saber-beta]
seeds: 20
set: {failures.random: [{mode: silent, rate: 0}]}
grid:
  failures.random.0.rate: [0, 0.002, 0.005, 0.01, 0.02, 0.05]
