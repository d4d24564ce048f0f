# Arm angle reference [rad] for the swing-up: hold at 0 while it swings up and is caught
# (about 4.7 s) and the arm comes back (at 1 rad/s from up to 3.9 rad), then swing the
# balanced arm by 0.5 rad and back, slowly: the balance's arm weight is soft (the catch
# must not throw an arm that is far out).
initial: {alpha: 0.0}
segments:
  - duration: 9.0
  - duration: 2.0
    alpha: {shape: min_jerk, to: 0.5}
  - duration: 1.5
  - duration: 2.0
    alpha: {shape: min_jerk, to: 0.0}
  - duration: 2.5
