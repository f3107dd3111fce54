# Paper case 1 with the unstated details that fit Table 3 best: studies/paper_fit.py, trial 61,
# distance 0.197, 7 of the paper's 8 claims (docs/reproduction.md, "What the paper's
# setup would have to be"). Every other key is the canonical scenarios/paper/'s;
# the fitted ones say so.
name: case1
description: "Case 1 fitted to Table 3 by studies/paper_fit.py"

simulation:
  dt: 0.025          # step Delta t [s] (paper: 0.025 s)
  duration: 80       # simulated time T [s] (3200 steps; one lap of the rectangle)
  integrator: rk4    # rk4 | euler, scheme of eq. 1 over a step
  seed: 1            # seed of the initial draw (overridden by --seed)

swarm:
  n_uav: 20          # number of UAVs N
  init:              # uniform initial draw, each UAV independently
    box_min: [-40, -40, 90]    # lower corner of the position box [x, y, h] [m]
    box_max: [40, 40, 110]     # upper corner of the position box [x, y, h] [m]
    speed_min: 5               # V_i(0) lower bound [m/s]
    speed_max: 15              # V_i(0) upper bound [m/s]
    heading_min: -3.141592653589793   # psi_i(0) lower bound [rad] (-pi)
    heading_max: 3.141592653589793    # psi_i(0) upper bound [rad] (pi)
    climb_rate: 0              # hdot_i(0) [m/s] (docs/model.md §5; the paper prints h_i(0) = 0)

vehicle:             # Table 1
  tau_v: 5           # airspeed time constant tau_v [s]
  tau_psi: 0.75      # heading time constant tau_psi [s]
  tau_hd: 0.3        # fitted: Table 1's pair as-printed
  tau_h: 1           # fitted: Table 1's pair as-printed
  v_min: 5           # minimum airspeed v_min [m/s] (eq. 2)
  v_max: 15          # maximum airspeed v_max [m/s] (eq. 2)
  n_max: 5           # maximum lateral overload n_max [g] (eq. 3)
  climb_max: 5       # maximum climb rate lambda_climb [m/s] (eq. 4)
  glide_max: -5      # maximum glide rate lambda_glide [m/s] (eq. 4; Table 1 prints the pair swapped)
  eq16_rate_term: one     # fitted: eq. 16's tau_i is undefined (docs/model.md §2)
  g: 9.81            # gravitational acceleration g [m/s^2]

control:             # Table 2
  flocking: altitude-consensus   # normal (eq. 8-13) | altitude-consensus (eq. 18-21); --method sets it
  avoidance: lm-apf              # apf (eq. 12) | lm-apf (eq. 22, Algorithm 1); --method sets it
  r: 25              # interaction radius r [m] (eq. 6)
  d: 20              # desired distance d [m] (eq. 7, 10)
  s_min: 0.5         # singularity guard of the pair potential's gradient s_min [m] (docs/model.md §3)
  normal:            # normal 3D flocking, eq. 9 and 13
    c1: 1            # velocity consensus c_1 [1/s]
    c2: 4            # pair potential c_2 [m^2/s^2]
    c4: 1            # leader velocity c_4 [1/s]
    c5: 2            # leader position c_5 [1/s^2]
  altitude_consensus:  # eq. 18 and 21
    c_p: 1           # horizontal velocity consensus c_p [1/s]
    c_q: 4           # horizontal pair potential c_q [m^2/s^2]
    c_ql: 1          # fitted: Table 2 symbol-list (docs/model.md §3)
    c_pl: 2          # fitted: Table 2 symbol-list (docs/model.md §3)
    c_hd: 1          # climb-rate consensus c_hdot [1/s]
    c_h: 2           # altitude consensus c_h [1/s^2]
    c_hdl: 1         # leader climb-rate c_hdot^l [1/s]
    c_hl: 2          # leader altitude c_h^l [1/s^2]
  potential:         # repulsive potential U_o, eq. 11
    eta: 100         # scaling factor eta [m^4/s^2]
    rho0: 20         # detection range rho_0 [m]
    rho_min: 0.1     # below this distance U_o continues linearly [m] (guard, not in the paper)
  apf:               # basic APF, eq. 12
    c3: 1            # gain c_3 [-]
  lm_apf:            # improved APF, eq. 22 and Algorithm 1
    c_o: 0.296       # fitted: the paper gives no value (docs/model.md §4)
    nu_init: 1       # damping nu at t = 0 [1/s^2]
    nu_min: 1.0e-6   # lower bound of nu [1/s^2]
    nu_max: 1.0e+6   # upper bound of nu [1/s^2]
    max_iterations: 200  # cap on Algorithm 1's steps per call

leader:              # virtual leader, q_L(0) = [20, 0, 100]
  type: polyline
  waypoints: [[20, 0], [270, 0], [270, 150], [20, 150]]   # [x, y] [m]
  closed: true       # back to the first waypoint: perimeter 800 m, one lap in 80 s
  speed: 10          # ground speed [m/s]
  altitude: 100      # h_L before the first step [m]
  altitude_steps:    # h_L from time t on [s, m]; hdot_L = 0
    - {t: 25.867, h: 135.7}  # fitted: the steps' size and times, drawn in the paper's figure, not given
    - {t: 40.867, h: 100}  # fitted: as the first step
    - {t: 65.867, h: 64.3}  # fitted: as the first step

obstacles:           # two towers, unbounded in height
  - {type: cylinder, axis: [258, 39], radius: 4.86}  # fitted: the paper gives no obstacles; its captions place the encounter at t = 25 s
  - {type: cylinder, axis: [258, -39], radius: 4.86}  # fitted: as the first

metrics:
  collision_radius: 1   # two UAVs closer than this collide [m]

output:
  states_every: 4       # states.csv keeps every k-th step, here every 0.1 s (1: every step; 0: none)
  states_max_uav: 1000  # no states.csv above this many UAVs

comms:               # fitted: links as a real system runs them; the paper does not say
  period: 0.1        # seconds between broadcasts
  delay: 0.025        # latency of every message [s]
