description: >-
  Zero torque: the wheel rolls freely and the slip is (almost) zero, so theta is unobservable.
duration_s: 12.0
rate_hz: 1000
noise_variance: 0.1
seed: 20030105
v0_m_s: 30.0
theta:
  start: 1.0
torque:
  start: 0.0
