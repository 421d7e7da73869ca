dbc: production_style.dbc
wheel_radius_m: 0.3
omega:
  message: WHEEL_SPEEDS
  signals: [WHEEL_SPEED_RL, WHEEL_SPEED_RR]
  unit: km/h
? "\n\n  "
: null
