# Arm angle reference [rad] for the balancing pendulum: hold while it is caught, swing the
# arm by 0.5 rad and back, hold.
initial: {alpha: 0.0}
segments:
  - duration: 1.5
  - duration: 1.5
    alpha: {shape: min_jerk, to: 0.5}
  - duration: 1.5
    alpha: {shape: min_jerk, to: 0.0}
  - duration: 1.0
