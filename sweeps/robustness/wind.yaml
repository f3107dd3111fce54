# Robustness to wind (docs/robustness.md): a steady wind along x (the first leg of case 1)
# with moderate Dryden turbulence at every level; links perfect.
name: robustness-wind
scenarios: [../../scenarios/paper/case1.yaml, ../../scenarios/paper/case2.yaml]
laws: [normal, proposed, olfati-saber+olfati-saber-beta]
seeds: 20
set: {environment.wind.mean: [0, 0, 0], environment.wind.turbulence: moderate}
grid:
  environment.wind.mean.0: [0, 2, 4, 6, 8]
