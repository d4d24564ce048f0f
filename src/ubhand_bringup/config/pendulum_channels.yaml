# The Quanser rotary inverted pendulum (thesis 7.4, Table 7.1) on a Sensoray 626: motor
# voltage on DAC 0 (through a unity-gain amplifier, ASSUMED), the arm's potentiometer on
# ADC 0 (P_s = 1.637 rad/V, eq. (7.14)) and the pendulum's 4096-count encoder on counter 0
# (E_r = 651.9 counts/rad), which counts from where it was powered: hanging, theta = pi from
# upright (the offset), as on the real pendulum.
board: s626
sample_clock: {counter: 5, period: 0.001}
actuators:
  v: {dac: 0, scale: 1.0, limit: 10.0}
encoders:
  theta: {counter: 0, counts_per_rev: 4096, sign: 1, offset: 3.141592653589793}
analog_inputs:
  alpha: {adc: 0, scale: 1.637, joint: alpha, field: position}
