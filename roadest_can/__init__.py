"""roadest-can: tire/road friction estimation on a CAN bus."""

__version__ = "0.1.0"
