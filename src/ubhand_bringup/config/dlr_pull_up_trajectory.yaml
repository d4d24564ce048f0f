# Motor angles [rad] of the identification's pull-up run (thesis 5.6.1, Fig. 5.9): alpha
# lifts the link against gravity, ever faster (the fast moves make the element's damping
# show), and never lets it down so far that its element unloads: at alpha = 0.7 the link
# hangs at -0.15 rad on 1.9 N, at 5.9 it stands at -1.24 rad on 12 N. The wider the force
# range, the better k and gamma are told apart: up to 9 N only (alpha 3.85), the offline
# fit's gamma came out 5.2 % off instead of 0.0 % (docs/identification.md). beta stays
# backed off, its element slack throughout. The plant starts at rest at alpha = 0.62.
initial: {alpha: 0.62, beta: -6.0}
segments:
  - duration: 1.0                                  # outputs enabled; estimation starts at 1 s
  - duration: 2.5
    alpha: {shape: min_jerk, to: 5.9}
  - duration: 2.5
    alpha: {shape: min_jerk, to: 0.7}
  - duration: 1.5
    alpha: {shape: min_jerk, to: 5.9}
  - duration: 1.5
    alpha: {shape: min_jerk, to: 0.7}
  - duration: 1.0
    alpha: {shape: min_jerk, to: 5.9}
  - duration: 1.0
    alpha: {shape: min_jerk, to: 0.7}
  - duration: 1.0                                  # hold
