kind: car
description: >-
  Compact SUV (front-wheel drive), dry asphalt (theta 1.0, mu_max 1.0) that turns wet
  (theta 1.6, mu_max 0.63) over 20 m from 700 m on. Cruise at 60 km/h, accelerate, brake and
  cruise again on the dry part; the same on the wet part, with a firmer brake phase.
vehicle: compact_suv
duration_s: 60.0
seed: 16001
v0_m_s: 16.667
road:
  along: distance
  theta:
    start: 1.0
    changes:
      - {at: 700.0, to: 1.6, over: 20.0, shape: smooth}
driver:
  - {action: cruise, for_s: 8.0, speed_kmh: 60.0}
  - {action: accelerate, for_s: 4.0, accel_m_s2: 2.5}
  - {action: cruise, for_s: 6.0, speed_kmh: 90.0}
  - {action: brake, for_s: 3.0, decel_m_s2: 4.0}
  - {action: cruise, for_s: 9.0, speed_kmh: 60.0}
  - {action: accelerate, for_s: 4.0, accel_m_s2: 2.5}
  - {action: cruise, for_s: 8.0, speed_kmh: 80.0}
  - {action: brake, for_s: 3.0, decel_m_s2: 5.0}
  - {action: cruise, for_s: 15.0, speed_kmh: 50.0}
