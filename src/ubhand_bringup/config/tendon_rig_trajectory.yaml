# Output-tension set-point of the rig [N]: a filtered step, then a 1 Hz sine.
initial: {tension: 2.0}
segments:
  - duration: 0.5
  - duration: 1.5
    tension: {shape: step, to: 8.0, tau: 0.02}
  - duration: 2.0
    tension: {shape: sine, amplitude: 3.0, frequency: 1.0}
