dbc: production_style.dbc
wheel_radius_m: ÿþ0.3
