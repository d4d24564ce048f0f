"""Simulated plants, integrators, the virtual Sensoray 626 board and the plant node."""
