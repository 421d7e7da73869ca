kind: car
description: >-
  Compact SUV, dry then snow from 400 m (theta 3.0), with sensor and bus faults for the
  estimator's bad-input handling (issue 16 item 9): the rear-left wheel's fault bit (its speed
  0) for 4 s, the front-right speed frozen for 2 s while braking, the brake switch stuck off for
  3 s of braking, an implausible accelerometer offset of +8 m/s^2 for 1 s, and WHEEL_SPEEDS
  silent for 0.5 s.
vehicle: compact_suv
duration_s: 45.0
seed: 16005
v0_m_s: 16.667
road:
  along: distance
  theta:
    start: 1.0
    changes:
      - {at: 400.0, to: 3.0, over: 10.0, shape: smooth}
driver:
  - {action: cruise, for_s: 5.0, speed_kmh: 60.0}
  - {action: accelerate, for_s: 4.0, accel_m_s2: 2.0}
  - {action: brake, for_s: 3.0, decel_m_s2: 3.5}
  - {action: cruise, for_s: 14.0, speed_kmh: 60.0}
  - {action: brake, for_s: 3.0, decel_m_s2: 3.0}
  - {action: accelerate, for_s: 3.0, accel_m_s2: 1.5}
  - {action: cruise, for_s: 13.0, speed_kmh: 50.0}
faults:
  - {kind: wheel_fault, wheel: rl, from_s: 6.0, until_s: 10.0}
  - {kind: wheel_frozen, wheel: fr, from_s: 9.5, until_s: 11.5}
  - {kind: accel_offset, value: 8.0, from_s: 15.0, until_s: 16.0}
  - {kind: drop, message: WHEEL_SPEEDS, from_s: 20.0, until_s: 20.5}
  - {kind: brake_stuck, value: 0, from_s: 26.0, until_s: 29.0}
