kind: car
description: >-
  The car HIL run on vcan (tests/vcan/test_hil_car.py) and the live benchmark in vehicle mode
  (benchmarks/vehicle_bench.py): compact SUV on dry asphalt (theta 1.0) for 10 s, wheel speeds
  and acceleration at 100 Hz (the rate of a real car's wheel-speed message), the brake at 50 Hz,
  SPEED at 20 Hz, no drive-force message (the RAV4 map has none); cruise, a firm acceleration and
  a firm brake: the excitation of a dry road that must never be reported as low friction. Short,
  and the truth at 50 Hz, because the emulated VM simulates it first and then plays it beside
  the gateway and the scorer. No foreign traffic: on SocketCAN the gateway's kernel filter keeps
  it out (the foreign-flood HIL test shows that).
vehicle: compact_suv
duration_s: 10.0
seed: 16006
v0_m_s: 16.667
road:
  along: distance
  theta: {start: 1.0}
bus:
  foreign_traffic: null
  drive_force: false
  wheel_speeds_hz: 100.0
  kinematics_hz: 100.0
  brake_module_hz: 50.0
  speed_hz: 20.0
  truth_hz: 50.0
driver:
  - {action: cruise, for_s: 2.0, speed_kmh: 60.0}
  - {action: accelerate, for_s: 3.0, accel_m_s2: 2.5}
  - {action: cruise, for_s: 1.0, speed_kmh: 85.0}
  - {action: brake, for_s: 3.0, decel_m_s2: 5.0}
  - {action: cruise, for_s: 1.0, speed_kmh: 50.0}
