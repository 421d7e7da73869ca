"""The four-wheel virtual ECU: a two-axle car on LuGre tyres, its driver, ABS/TCS and its bus."""
