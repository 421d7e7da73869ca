dbc: production_style.dbc
wheel_radius_m: 0.3
omega:
  message: WHEEL_SPEEDS
  signals: [WHEEL_SPEED_RL, WHEEL_SPEED_RR]
  unit: km/h
  counter: COUNTER
  checksum: {signal: CHECKSUM, algorithm: sum}
torque:
  message: DRIVETRAIN
  signals: [ENGINE_TORQUE]
  unit: N m
  gear_ratio: 10.0
  driven_wheels: 2
  counter: {signal: COUNTER, max_delta: 2}
  checksum: {signal: CHECKSUM, algorithm: sum}
