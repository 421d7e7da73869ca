# A compact SUV of the 2019 Toyota RAV4's class (front-wheel drive version), for the
# vehicle-level estimator and the four-wheel virtual ECU. SI units. Loaded by
# roadest_can.vehicle.profile.load_vehicle_profile (unknown keys are an error).
name: compact_suv

# Toyota's published kerb weight of the 2019 RAV4 is 1,550-1,700 kg by trim (LE FWD about
# 1,590 kg, 2.5 L AWD about 1,660 kg); issue 16 takes about 1,660 kg. Plus a 75 kg driver.
mass_kg: 1735.0

# 225/65 R17: unloaded radius (17 x 25.4 / 2 + 0.65 x 225) = 362 mm; the dynamic rolling radius
# of a radial tyre is about 0.975 of it (Pacejka, Tyre and Vehicle Dynamics, 3rd ed., sec. 7.2).
# The ABS ECU sends km/h with its own nominal radius; real wheels differ by 0.1-2 % (wear,
# pressure, load), which the vehicle estimator calibrates online.
wheel_radius_m: {front: 0.353, rear: 0.353}

# A 17" alloy wheel with tyre (about 22 kg, radius of gyration about 0.28 m: 1.0 kg m^2)
# plus brake disc and half shaft (about 0.2 kg m^2): typical figures for this size
# (Gillespie, Fundamentals of Vehicle Dynamics, ch. 2, and manufacturers' rim data).
wheel_inertia_kg_m2: 1.2

# Front-engine, front-wheel-drive SUVs carry 57-60 % on the front axle at kerb weight
# (published axle weights of the RAV4 2019: about 940 kg front, 680 kg rear).
front_load_share: 0.58

# Not published; 0.65 m is the usual estimate for a compact SUV (ground clearance 0.21 m,
# overall height 1.70 m; NHTSA's static stability measurements of SUVs of this size give
# 0.60-0.70 m).
cg_height_m: 0.65

wheelbase_m: 2.69          # m, Toyota's published wheelbase (2,690 mm)

# Cd 0.33 (Toyota, 2019 RAV4 press kit) times a frontal area of about 2.6 m^2
# (width 1.855 m x height 1.70 m x 0.83 fill factor).
drag_area_m2: 0.86
air_density_kg_m3: 1.2     # kg/m^3, sea level, 20 degC

# Passenger-car tyres on asphalt: 0.008-0.012 (Gillespie ch. 4); low-rolling-resistance OE tyre.
rolling_resistance: 0.010

# The base RAV4 is front-wheel drive (the AWD version would be `all`; the shared recording does
# not say which it is, see data/rav4_2019/SOURCE.md).
driven_axle: front

# mu_max = mu_s / theta: theta 0.8 is a peak friction of 1.25 (a grippy dry road), 20 is 0.05
# (wet, polished ice: the ice band is 0.05-0.2, roadest_can/vehicle/road_class.py). Outside this
# range theta is not physical and is clamped. (It ended at 10, mu_max 0.10: an ice road of 0.10,
# the middle of the band, then rested on the limit and was never OK, DEGRADED instead:
# scripts/foreign_car_check.py.)
theta_range: [0.8, 20.0]

# LuGre tyre per unit normal load (eq. (3)-(6), names as configs/vehicle.yaml). A modelling
# choice: the paper's Table 1 tyre has a slip stiffness sigma0 L / kappa = 9 per unit slip, a
# soft tyre beside a real passenger tyre (20-50 for mu against slip; Gustafsson, Automatica
# 1997, measured slip slopes of 30-50 on dry asphalt). The shared RAV4 recording shows 40-55
# (mean slip of the front axle against the rear at mu 0.1-0.2 in traction and braking,
# docs/vehicle.md). So the shape of the paper's model is kept (kappa, L, v_s, sigma2) and sigma0
# is raised to give 200 x 0.25 / 1.1 = 45; the vehicle estimator carries a stiffness
# nuisance of 1/1.6 .. 1.6 around it. mu_s / mu_c of 1.0 / 0.8 is a dry-asphalt peak and
# sliding friction; theta = 1 is then a dry road with mu_max 1.0.
tyre:
  sigma0: 200.0            # 1/m
  sigma1: 2.0              # s/m   bristle damping: not identifiable from a bus at <= 100 Hz
                           #       (the bristle mode has time constant L/(kappa v) < 15 ms
                           #       above 15 m/s); the paper's 4.95 scaled by sqrt(40/130)
                           #       would be 2.7, 2.0 keeps the mode well damped
  sigma2: 0.0018           # s/m   (Table 1)
  mu_c: 0.8
  mu_s: 1.0
  v_s: 12.5                # m/s   (Table 1)
  L: 0.25                  # m     (Table 1; a 225 mm tyre's contact patch is 0.15-0.20 m long)
  kappa: 1.1               # -     (Table 1)
