# Wiring of the DLR antagonistic joint to a Sensoray 626 (used by the DAQ bridge, for any
# backend, and by the simulated plant's virtual board).
board: s626
sample_clock: {counter: 5, period: 0.001}   # counter 5 counts the 1 ms sample ticks
actuators:
  # Current amplifier 1 A/V (ASSUMPTION) times K_m = 0.106 N m/A (Table 5.1): 0.106 N m/V.
  alpha: {dac: 0, scale: 0.106, limit: 1.0}
  beta: {dac: 1, scale: 0.106, limit: 1.0}
encoders:
  # ASSUMPTION: 4096-line encoders with x4 quadrature decoding on the joint and both motors.
  theta: {counter: 0, counts_per_rev: 16384, sign: 1}
  alpha: {counter: 1, counts_per_rev: 16384, sign: 1}
  beta: {counter: 2, counts_per_rev: 16384, sign: 1}
