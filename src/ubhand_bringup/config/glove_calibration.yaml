# Example per-user calibration of an 18-sensor CyberGlove-style glove (see
# ubhand_control/core/glove.py for the framing). angle [rad] = gain * raw + offset.
# The joint names are the UB Hand's independent joints (the kinematics task's set-point
# names in mode joint): thumb abduction drives thumb_rotation, each finger's MCP its
# proximal joint and its PIP its medial one (the distal joint follows the medial). The
# numbers are ASSUMED (raw 1..255 spread over the joint's range, Table 2.1), to be
# measured per user.
sensors: 18
timeout: 0.1          # s without a good record -> safe stop
joints:
  - {name: thumb_rotation, sensor: 0, gain: 0.003937, offset: -0.503937, min: -0.5, max: 0.5}
  - {name: thumb_flexion, sensor: 1, gain: 0.004724, offset: -0.004724, min: 0.0, max: 1.2}
  - {name: index_proximal, sensor: 5, gain: 0.006184, offset: -0.006184, min: 0.0, max: 1.5708}
  - {name: index_medial, sensor: 6, gain: 0.006184, offset: -0.006184, min: 0.0, max: 1.5708}
  - {name: middle_proximal, sensor: 8, gain: 0.006184, offset: -0.006184, min: 0.0, max: 1.5708}
  - {name: middle_medial, sensor: 9, gain: 0.006184, offset: -0.006184, min: 0.0, max: 1.5708}
  - {name: ring_proximal, sensor: 12, gain: 0.006184, offset: -0.006184, min: 0.0, max: 1.5708}
  - {name: ring_medial, sensor: 13, gain: 0.006184, offset: -0.006184, min: 0.0, max: 1.5708}
  - {name: little_proximal, sensor: 15, gain: 0.006184, offset: -0.006184, min: 0.0, max: 1.5708}
  - {name: little_medial, sensor: 16, gain: 0.006184, offset: -0.006184, min: 0.0, max: 1.5708}
