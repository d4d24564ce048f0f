# Fingertip manipulation (thesis 2.7, Fig. 2.21b and 2.22) for the UB Hand 3 in Cartesian
# space: channels <finger>_tip_x/_y/_z [m] in the hand frame (x towards the fingertips,
# z out of the palm), for the kinematics task's `mode: fingertip` (or `impedance`):
#   .venv/bin/hand_demo --mode fingertip --trajectory config/ub_hand_fingertip.yaml
# Index and thumb close on a can-sized object (tips 75 mm apart), roll it by moving both
# tips up and down together, and open again. The waypoints are fingertip positions of
# evenly spaced joint postures, so that the straight moves between them stay within the
# fingers' reach (a straight line from the open hand to the grasp leaves it by 8 mm).
initial: {index_tip_x: 0.1799, index_tip_y: 0.0295, index_tip_z: 0.0, thumb_tip_x: 0.0803, thumb_tip_y: 0.111, thumb_tip_z: 0.010}
segments:
  - duration: 0.2                                    # the open hand
  - duration: 0.3                                    # close, waypoint 0
    index_tip_x: {shape: min_jerk, to: 0.1779}
    index_tip_y: {shape: min_jerk, to: 0.0338}
    index_tip_z: {shape: min_jerk, to: 0.0154}
    thumb_tip_x: {shape: min_jerk, to: 0.0824}
    thumb_tip_y: {shape: min_jerk, to: 0.1067}
    thumb_tip_z: {shape: min_jerk, to: 0.0278}
  - duration: 0.35                                   # close, waypoint 1
    index_tip_x: {shape: min_jerk, to: 0.1703}
    index_tip_y: {shape: min_jerk, to: 0.0358}
    index_tip_z: {shape: min_jerk, to: 0.0362}
    thumb_tip_x: {shape: min_jerk, to: 0.08}
    thumb_tip_y: {shape: min_jerk, to: 0.0952}
    thumb_tip_z: {shape: min_jerk, to: 0.0541}
  - duration: 0.35                                   # close, waypoint 2
    index_tip_x: {shape: min_jerk, to: 0.1575}
    index_tip_y: {shape: min_jerk, to: 0.0364}
    index_tip_z: {shape: min_jerk, to: 0.054}
    thumb_tip_x: {shape: min_jerk, to: 0.0739}
    thumb_tip_y: {shape: min_jerk, to: 0.0773}
    thumb_tip_z: {shape: min_jerk, to: 0.0747}
  - duration: 0.35                                   # close, waypoint 3
    index_tip_x: {shape: min_jerk, to: 0.1408}
    index_tip_y: {shape: min_jerk, to: 0.0353}
    index_tip_z: {shape: min_jerk, to: 0.0674}
    thumb_tip_x: {shape: min_jerk, to: 0.0661}
    thumb_tip_y: {shape: min_jerk, to: 0.0547}
    thumb_tip_z: {shape: min_jerk, to: 0.0872}
  - duration: 1.0                                    # roll the object along z
    index_tip_z: {shape: sine, amplitude: 0.005, frequency: 1.0}
    thumb_tip_z: {shape: sine, amplitude: 0.005, frequency: 1.0}
  - duration: 0.3                                   # open, waypoint 2
    index_tip_x: {shape: min_jerk, to: 0.1575}
    index_tip_y: {shape: min_jerk, to: 0.0364}
    index_tip_z: {shape: min_jerk, to: 0.054}
    thumb_tip_x: {shape: min_jerk, to: 0.0739}
    thumb_tip_y: {shape: min_jerk, to: 0.0773}
    thumb_tip_z: {shape: min_jerk, to: 0.0747}
  - duration: 0.3                                   # open, waypoint 1
    index_tip_x: {shape: min_jerk, to: 0.1703}
    index_tip_y: {shape: min_jerk, to: 0.0358}
    index_tip_z: {shape: min_jerk, to: 0.0362}
    thumb_tip_x: {shape: min_jerk, to: 0.08}
    thumb_tip_y: {shape: min_jerk, to: 0.0952}
    thumb_tip_z: {shape: min_jerk, to: 0.0541}
  - duration: 0.3                                   # open, waypoint 0
    index_tip_x: {shape: min_jerk, to: 0.1779}
    index_tip_y: {shape: min_jerk, to: 0.0338}
    index_tip_z: {shape: min_jerk, to: 0.0154}
    thumb_tip_x: {shape: min_jerk, to: 0.0824}
    thumb_tip_y: {shape: min_jerk, to: 0.1067}
    thumb_tip_z: {shape: min_jerk, to: 0.0278}
  - duration: 0.3
