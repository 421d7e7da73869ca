"""An independent car simulator to check the vehicle estimator (scripts/foreign_car_check.py).

Written from textbook vehicle dynamics, sharing no code with ``roadest_can.carsim`` or the
estimator: Pacejka Magic Formula tyres (the road's peak friction ``mu_max`` is the truth), a
transient-slip (relaxation length) contact model, load transfer with a pitch lag, an ABS that
estimates its reference speed from the wheels, traction control on the undriven wheels' speed,
a wheel-speed sensor that averages over its frame period, an accelerometer that pitches with the
body. Its frames are encoded with cantools from the car's own DBC; the checksums are written
here, not taken from ``roadest_can``.
"""
