# Position and stiffness trajectory of the DLR joint demo (~10 s of simulated time).
# Channels: theta [rad], stiffness [N m/rad] (S_0 = 45 N m/rad; S >= S_0 + S_T = 50).
initial: {theta: 0.0, stiffness: 80.0}
segments:
  - duration: 1.0                                         # settle at the pretension
  - duration: 1.5
    theta: {shape: min_jerk, to: 0.3}                     # smooth move
  - duration: 1.5
    stiffness: {shape: step, to: 160.0, tau: 0.05}        # filtered stiffness step
  - duration: 2.0
    theta: {shape: sine, amplitude: 0.1, frequency: 1.0}  # position sine at high stiffness
  - duration: 1.5
    theta: {shape: step, to: 0.0, tau: 0.03}              # filtered position step back
    stiffness: {shape: min_jerk, to: 70.0}
  - duration: 2.5                                         # hold: steady-state errors
