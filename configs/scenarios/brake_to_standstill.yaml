description: >-
  Dry road, constant braking at -1.5 N m from 8 m/s until the car stops; the brake then holds the
  locked wheel. theta is unobservable once the car stands still.
duration_s: 14.0
rate_hz: 1000
noise_variance: 0.1
seed: 20030104
v0_m_s: 8.0
theta:
  start: 1.0
torque:
  start: 0.0
  changes:
    - {at_s: 0.0, to: -1.5, over_s: 0.2, shape: smooth}
