"""A whole car: its profile (masses, wheels, tyre), road classes and the vehicle-level estimator."""
