kind: car
description: >-
  Compact SUV on a dry road (theta 1.0) with a 120 m ice patch (theta 8.0, mu_max 0.125) from
  350 m: a brake phase on dry asphalt first; on the ice the driver brakes at 4 m/s^2 (ABS holds
  the slip), accelerates (traction control), and cruises back onto dry asphalt.
vehicle: compact_suv
duration_s: 45.0
seed: 16002
v0_m_s: 19.444
road:
  along: distance
  theta:
    start: 1.0
    changes:
      - {at: 350.0, to: 8.0, over: 2.0, shape: linear}
      - {at: 470.0, to: 1.0, over: 2.0, shape: linear}
driver:
  - {action: cruise, for_s: 6.0, speed_kmh: 70.0}
  - {action: brake, for_s: 2.0, decel_m_s2: 3.0}
  - {action: cruise, for_s: 13.0, speed_kmh: 60.0}
  - {action: brake, for_s: 3.0, decel_m_s2: 4.0}
  - {action: accelerate, for_s: 3.0, accel_m_s2: 2.0}
  - {action: cruise, for_s: 18.0, speed_kmh: 60.0}
