# Reading wheel speed from a production car's own DBC (see docs/protocol.md, "Signal maps").
# Paths are relative to this file.
dbc: ../../dbc/examples/toyota_like.dbc
dbc_strict: true
wheel_radius_m: 0.31            # m, dynamic rolling radius of the tyre
omega:
  message: WHEEL_SPEEDS
  signals: [WHEEL_SPEED_FL]     # one wheel; list several to use their mean
  unit: km/h                    # km/h | m/s | rpm | rad/s
  counter: null                 # this message has none
  checksum: null
  period_s: null                # learned from the traffic (about 12.5 ms here)
# No wheel-torque message on this bus: the gateway runs without the input and reports DEGRADED.
torque: null
