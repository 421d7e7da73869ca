kind: car
description: >-
  Compact SUV on dry asphalt (theta 1.0) the whole way: one acceleration, then a long steady
  cruise at 100 km/h over a hill (up 5 % from 700 m, down 3 % from 1100 m, level from 1500 m:
  the accelerometer reads the slope, the wheels carry the weight's share), with no excitation
  (no claim should be made), a gentle speed change and a moderate brake at the end.
vehicle: compact_suv
duration_s: 90.0
seed: 16003
v0_m_s: 13.889
road:
  along: distance
  theta: {start: 1.0}
  grade:                        # % (rise over run x 100), uphill > 0
    start: 0.0
    changes:
      - {at: 700.0, to: 5.0, over: 100.0, shape: smooth}
      - {at: 1100.0, to: -3.0, over: 100.0, shape: smooth}
      - {at: 1400.0, to: 0.0, over: 100.0, shape: smooth}
driver:
  - {action: accelerate, for_s: 6.0, accel_m_s2: 2.0}
  - {action: cruise, for_s: 60.0, speed_kmh: 100.0}
  - {action: cruise, for_s: 12.0, speed_kmh: 90.0, sine_m_s2: 0.3, sine_hz: 0.2}
  - {action: brake, for_s: 3.0, decel_m_s2: 3.0}
  - {action: cruise, for_s: 9.0, speed_kmh: 70.0}
