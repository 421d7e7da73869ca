# One-wheel LuGre tire/road model: parameters of Matusko, Petrovic & Peric (2003), Table 1,
# which is the Canudas de Wit & Tsiotras (CDC 1999) parameter set. Units are SI.
# Loaded by roadest_can.physics.params.load_vehicle_params (unknown keys are an error).

sigma0: 40.0        # 1/m    bristle stiffness (Table 1 says "N/m"; F/Fn is dimensionless, so 1/m)
sigma1: 4.9487      # s/m    bristle damping. Table 1 prints "49487": the decimal point was lost;
                    #        the CDC 1999 set (and every public script using it) has 4.9487.
sigma2: 0.0018      # s/m    viscous relative damping (Table 1)
mu_c: 0.5           # -      Coulomb friction coefficient (Table 1)
mu_s: 0.9           # -      static friction coefficient (Table 1)
v_s: 12.5           # m/s    Stribeck velocity (Table 1)
L: 0.25             # m      contact patch length (Table 1)
r: 0.25             # m      wheel radius (Table 1)
m: 5.0              # kg     quarter-vehicle mass (Table 1)
J: 0.2344           # kg m^2 wheel inertia (Table 1)
Fn: 14.0            # N      normal load (Table 1 writes kg m^2/s^2; it multiplies a dimensionless F/Fn)
kappa: 1.1          # -      Deur's lumped-model factor (Table 1; Deur 2001: ~1 at full sliding, ~2 at small slip)

# Not in the paper. Eq. (2) has a viscous wheel-bearing term sigma_omega*omega; Table 1 gives no
# value, so its simulations cannot have used one we could know. 0 here: the paper's parameter set
# as printed, and what an independent implementation of eq. (7) from Table 1 has. Set it for a real
# vehicle, calibrated: theta is weakly observable at the slips of normal braking, so an unmodelled
# wheel torque maps into a large theta error (measured: plant and estimator disagreeing by
# 0.001 N m s/rad, i.e. 0.12 N m at 30 m/s, raised the theta ISE of the paper scenario from 0.02 to
# 3.2; `docs/model.md`). Both the plant and the estimators use this value.
sigma_omega: 0.0    # N m s/rad

# Model form. Eq. (1)/(3) put sigma2*v_r into F, which drives both the car and the wheel; eq. (7),
# the model the paper simulates, keeps sigma2*v_r in the v row only. false = eq. (7) as printed
# (the default: the paper's model, and what a reader implementing eq. (7) gets); true = F of
# eq. (3) in both rows. sigma2 is tiny, yet the estimate notices: an eq. (7) plant read with the
# other form doubled the theta ISE of the paper scenario (0.02 -> 0.04).
sigma2_in_wheel_row: false

# Smoothing of |x| as sqrt(x^2 + eps^2), so that |v_r|, sqrt(|v_r/v_s|) and |omega| are
# differentiable at 0 (see roadest_can/physics/lugre.py). Far below the slip speeds that matter.
abs_eps_m_s: 1.0e-4     # m/s    for v_r
abs_eps_rad_s: 1.0e-3   # rad/s  for omega
