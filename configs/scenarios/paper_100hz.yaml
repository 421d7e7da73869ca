# The paper scenario sampled at 100 Hz (as wheel speeds come on a real CAN bus); otherwise
# identical to paper.yaml (whose comments justify every choice). Same seed: different noise draws.
description: >-
  Paper scenario at 100 Hz:
  dry for 0-2 s, step to wet at 2 s, smooth change wet -> snow from 4 s to 9 s,
  snow after; 12 s of braking at -1.8 N m with a 1 Hz, 0.2 N m sine for excitation.
duration_s: 12.0
rate_hz: 100           # Hz: a real car's wheel-speed message rate (50-100 Hz)
noise_variance: 0.1    # (rad/s)^2, R of the omega measurement: the paper's Figure 5 value
seed: 20030101         # numpy.random.default_rng seed of the measurement noise
v0_m_s: 30.0           # m/s; this braking (F ~ -4 N, m = 5 kg) ends at 20.5 m/s: the car never stops
# omega0_rad_s not given: the wheel starts free rolling, omega = v0/r = 120 rad/s.

# theta scales g(v_r) by 1/theta. 1/theta = 1, 0.8, 0.6, 0.4 is the Canudas de Wit & Tsiotras
# (IEEE CDC 1999) parameter set of Table 1; reading them as dry asphalt, wet asphalt, snow and ice
# is plausible, not stated there (see /work/shared/paper/NOTES.md, "theta per surface").
# Dry 1.0, wet 1.25, snow 1/0.6 = 1.6667 (ice 2.5 is in ice_patch.yaml).
theta:
  start: 1.0                                              # dry asphalt
  changes:
    - {at_s: 2.0, to: 1.25}                               # sudden change to wet at t = 2 s
    - {at_s: 4.0, to: 1.6667, over_s: 5.0, shape: smooth} # wet -> snow from t = 4 s to 9 s

# The paper gives no torque profile. The choice: brake at -1.8 N m (smooth 0.2 s ramp-in) plus a
# 1 Hz sine of 0.2 N m, so |u| is 1.6 .. 2.0 N m.
# - theta observable: theta only matters when theta*sigma0*|v_r|/g is not small beside
#   kappa*r*|omega|/L, i.e. at slip of a few per cent and more. Measured with this file
#   (simulate(load_scenario("paper"))): |slip| rises 1 % -> 4.4 % during the dry 0.2-2 s (the slip
#   mode is slow, about 1 s), 4.4-5.9 % on wet, 5.9-8.3 % during the blend, 8.3-9.3 % on snow;
#   at v ~ 25 m/s a 1 % slip difference is about 1 rad/s of omega, three times the noise sigma.
# - no lock: peak tyre torque on snow r*Fn*mu_s/theta = 0.25*14*0.54 = 1.9 N m; this run uses at
#   most r*|F| = 1.1 N m of it. A constant -2.8 N m on snow from 30 m/s still does not lock the
#   wheel within 12 s (slip 48 %), so -2.0 N m has a wide margin.
# - the sine keeps the slip (and so the theta sensitivity of omega) varying: persistent excitation.
torque:
  start: 0.0
  changes:
    - {at_s: 0.0, to: -1.8, over_s: 0.2, shape: smooth}
  sine: {amplitude: 0.2, frequency_hz: 1.0, from_s: 0.2}
