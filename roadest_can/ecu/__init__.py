"""The virtual ECU: the simulated one-wheel plant played onto a CAN bus or into a candump log."""
