vehicle:
  tau_v: 3
  tau_v: 4
