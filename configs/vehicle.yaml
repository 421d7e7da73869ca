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

# Not in the paper. Eq. (2) has a viscous wheel-bearing term sigma_omega*omega, Table 1 gives no value.
# 1e-3 N m s/rad: at omega = 120 rad/s (30 m/s) it is 0.12 N m, about 5 % of the largest tyre torque
# this model carries on dry road (mu_s*Fn*r ~ 3 N m), which is the order of real bearing/brake drag
# relative to tyre torque. Both the plant and the estimator use it (a known, calibrated drag).
sigma_omega: 0.001  # N m s/rad

# Model form. The paper's eq. (1)/(3) put sigma2*v_r into F, and F drives both the car and the
# wheel; eq. (7) keeps sigma2*v_r in the v row only. true = the consistent physics (F of eq. (3) in
# both rows); false = eq. (7) literally. sigma2 is tiny, so the two differ by under 0.1 %.
sigma2_in_wheel_row: true

# Smoothing of |x| as sqrt(x^2 + eps^2), so that |v_r|, sqrt(|v_r/v_s|) and |omega| are
# differentiable at 0 (see roadest_can/physics/lugre.py). Far below the slip speeds that matter.
abs_eps_m_s: 1.0e-4     # m/s    for v_r
abs_eps_rad_s: 1.0e-3   # rad/s  for omega
