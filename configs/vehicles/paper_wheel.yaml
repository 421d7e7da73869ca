# The paper's laboratory wheel (Matusko, Petrovic & Peric 2003, Table 1) as a vehicle profile:
# wheel_params(...) of any wheel equals configs/vehicle.yaml exactly (tests/vehicle), so
# `roadest-can paper` and every paper figure are unchanged. Values and their sources are in
# configs/vehicle.yaml; the car-only keys below have no meaning on the rig and are set to the
# neutral values that make the one-wheel model: no drag, no rolling resistance.
name: paper_wheel
mass_kg: 20.0              # kg, 4 x the 5 kg quarter-vehicle mass of Table 1
wheel_radius_m: {front: 0.25, rear: 0.25}   # m (Table 1)
wheel_inertia_kg_m2: 0.2344                 # kg m^2 (Table 1)
front_load_share: 0.5      # equal quarters: each wheel carries m = 5 kg
normal_load_n: 14.0        # N (Table 1): the rig's load, not m g
cg_height_m: 0.25          # m, no load transfer on the rig matters (one wheel); set to r
wheelbase_m: 1.0           # m, not used by the one-wheel model
drag_area_m2: 0.0
rolling_resistance: 0.0
driven_axle: all
# mu_max = mu_s / theta: 0.75 is a peak friction of 1.2, the grippiest dry asphalt (Rajamani,
# roadest_can/vehicle/road_class.py); 4.0 (0.225, ice) is the estimators' upper theta_bounds. The
# gateway clamps the one-wheel estimators to this range too (intersected with theta_bounds) and
# never says OK while theta rests on a bound (docs/estimators.md, "Honest status").
theta_range: [0.75, 4.0]
tyre:
  sigma0: 40.0
  sigma1: 4.9487
  sigma2: 0.0018
  mu_c: 0.5
  mu_s: 0.9
  v_s: 12.5
  L: 0.25
  kappa: 1.1
  sigma_omega: 0.0
  sigma2_in_wheel_row: false
  abs_eps_m_s: 1.0e-4
  abs_eps_rad_s: 1.0e-3
