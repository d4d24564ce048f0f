# Example per-user calibration of an 18-sensor CyberGlove-style glove (see
# ubhand_control/core/glove.py for the framing). angle [rad] = gain * raw + offset.
# The joint names are the UB Hand's set-point channels; the numbers are ASSUMED
# (raw 1..255 spread over the joint's range), to be measured per user.
sensors: 18
timeout: 0.1          # s without a good record -> safe stop
joints:
  - {name: thumb_abduction, sensor: 0, gain: 0.00617, offset: 0.0, min: 0.0, max: 1.57}
  - {name: thumb_mcp, sensor: 1, gain: 0.00617, offset: 0.0, min: 0.0, max: 1.57}
  - {name: index_mcp, sensor: 5, gain: 0.00617, offset: 0.0, min: 0.0, max: 1.57}
  - {name: index_pip, sensor: 6, gain: 0.00617, offset: 0.0, min: 0.0, max: 1.57}
  - {name: middle_mcp, sensor: 8, gain: 0.00617, offset: 0.0, min: 0.0, max: 1.57}
  - {name: middle_pip, sensor: 9, gain: 0.00617, offset: 0.0, min: 0.0, max: 1.57}
  - {name: ring_mcp, sensor: 12, gain: 0.00617, offset: 0.0, min: 0.0, max: 1.57}
  - {name: ring_pip, sensor: 13, gain: 0.00617, offset: 0.0, min: 0.0, max: 1.57}
  - {name: little_mcp, sensor: 15, gain: 0.00617, offset: 0.0, min: 0.0, max: 1.57}
  - {name: little_pip, sensor: 16, gain: 0.00617, offset: 0.0, min: 0.0, max: 1.57}
