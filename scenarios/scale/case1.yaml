# Paper case 1 at any swarm size, at the paper's density: the geometry below is drawn for 20
# UAVs, and with `--n-uav N` (or --set swarm.n_uav=N) the initial box, the leader's rectangle
# and the towers grow by sqrt(N / 20) in x and y (swarm.scale_from_n_uav). Speeds, altitudes,
# gains and dt stay; the leader's lap takes sqrt(N / 20) times longer, so choose the length of
# the run with --duration. Every key not given is the paper's (docs/scenario-format.md).
#   wingflock run scenarios/scale/case1.yaml --n-uav 100000 --duration 10
name: scale-case1
description: "Paper case 1, density kept at any N: geometry scaled by sqrt(N / 20)"

simulation:
  duration: 20       # [s]; a lap of the scaled rectangle takes 80 sqrt(N / 20) s

swarm:
  n_uav: 20          # N; the geometry below is for 20 UAVs
  scale_from_n_uav: 20
  init:
    box_min: [-40, -40, 90]
    box_max: [40, 40, 110]

leader:
  type: polyline
  waypoints: [[20, 0], [270, 0], [270, 150], [20, 150]]
  closed: true
  speed: 10
  altitude: 100
  altitude_steps:    # times stretch with the path
    - {t: 25, h: 120}
    - {t: 40, h: 100}
    - {t: 65, h: 80}

obstacles:
  - {type: cylinder, axis: [200, 30], radius: 8}
  - {type: cylinder, axis: [200, -30], radius: 8}

output:
  states_every: 40      # states.csv every second (40 steps) ...
  states_max_uav: 1000  # ... and none above 1000 UAVs (it grows as N x steps)
