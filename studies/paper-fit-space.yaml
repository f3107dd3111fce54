# The search space of studies/paper_fit.py: each detail the paper leaves unstated, and what the
# fit may try for it (docs/reproduction.md, "What the paper's setup would have to be").
# A factor is either `choices: [...]` or `{low: L, high: H}` (with `log: true`: sampled on a log
# scale). A factor left out stays at its value in the first trial, the project's default.
eq16_rate_term: {choices: [exact, one, none]}      # eq. 16's tau_i, never defined (docs/model.md §2)
table1: {choices: [as-printed, swapped]}           # Table 1's [tau_hdot, tau_h], printed as a pair
table2: {choices: [as-read, symbol-list]}          # Table 2's (c_ql, c_pl): (2, 1), or (1, 2) by its symbol list
step_height: {low: 10, high: 50}                   # case 1's altitude steps +h, 0, -h about 100 m [m]
step_shift: {low: -10, high: 10}                   # and their times' shift from 25, 40, 65 s [s]
case1_towers_x: {low: 200, high: 260}              # case 1's towers' x [m]: met at t = 18 s (200) to 25 s (260, the corner)
case1_towers_y: {low: 20, high: 40}                # their offset either side of the first leg [m]
tower_radius: {low: 4, high: 16}                   # case 1's towers' radius [m]
c_o: {low: 0.25, high: 16, log: true}              # the improved APF's gain (never given, docs/model.md §4)
comms_period: {choices: [0, 0.05, 0.1, 0.2]}       # seconds between broadcasts; 0: every step (the paper is silent)
comms_delay: {low: 0, high: 0.1}                   # latency of every message [s]
# Table 2 states the obstacles' potential, eta = 100 and rho0 = 20, so the fit keeps them; to see
# how Table 3 depends on them, add e.g. `eta: {low: 25, high: 400, log: true}` and
# `rho0: {low: 10, high: 40}`.
