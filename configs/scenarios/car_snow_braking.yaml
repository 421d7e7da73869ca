kind: car
description: >-
  Compact SUV, dry road that turns to packed snow (theta 3.0, mu_max 0.33) from 10 s on
  (snowfall: a change in time, under every wheel at once); brakes at 3 m/s^2 on the snow and
  stops at 6 m/s^2 (ABS), with the wheels locking below the ABS cut-off speed.
vehicle: compact_suv
duration_s: 40.0
seed: 16004
v0_m_s: 13.889
road:
  along: time
  theta:
    start: 1.0
    changes:
      - {at: 10.0, to: 3.0, over: 5.0, shape: smooth}
driver:
  - {action: cruise, for_s: 4.0, speed_kmh: 50.0}
  - {action: brake, for_s: 2.0, decel_m_s2: 3.0}
  - {action: cruise, for_s: 12.0, speed_kmh: 60.0}
  - {action: brake, for_s: 2.5, decel_m_s2: 3.0}
  - {action: accelerate, for_s: 3.0, accel_m_s2: 1.5}
  - {action: cruise, for_s: 8.5, speed_kmh: 50.0}
  - {action: brake, for_s: 8.0, decel_m_s2: 6.0}
