"""Simulated plants, the virtual Sensoray 626 board and the lockstep graph."""
