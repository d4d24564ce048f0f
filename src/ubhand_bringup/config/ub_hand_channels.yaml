# Wiring of the UB Hand 3 to a Sensoray 626 through the two interfacing boards of thesis
# 2.6 (Fig. 2.18): 16 motor torques on 4 DAC channels in 4 slots (output board addressed on
# digital lines 0-1), and each actuator's potentiometer (motor angle) and tendon load cell
# (tension at the actuator) on the ADC in the same slot (input board, lines 2-3). One
# read/write cycle serves the 4 actuators of a slot with their own fresh readings; the
# whole hand is updated every 4 cycles (4 ms). ADC channels 8-15 are free for hinge sensors.
board: s626
sample_clock: {counter: 5, period: 0.001}
multiplexer: {select_lines: [0, 1], input_select_lines: [2, 3], slots: 4}
actuators:                      # motor torque; ASSUMED amplifier 0.05 N m/V; 0.42 N m = 70 N * R
  index_yaw_tendon: {dac: 0, slot: 0, scale: 0.05, limit: 0.42}
  index_proximal_tendon: {dac: 1, slot: 0, scale: 0.05, limit: 0.42}
  index_medial_tendon: {dac: 2, slot: 0, scale: 0.05, limit: 0.42}
  index_distal_tendon: {dac: 3, slot: 0, scale: 0.05, limit: 0.42}
  middle_proximal_tendon: {dac: 0, slot: 1, scale: 0.05, limit: 0.42}
  middle_medial_tendon: {dac: 1, slot: 1, scale: 0.05, limit: 0.42}
  middle_distal_tendon: {dac: 2, slot: 1, scale: 0.05, limit: 0.42}
  ring_proximal_tendon: {dac: 3, slot: 1, scale: 0.05, limit: 0.42}
  ring_medial_tendon: {dac: 0, slot: 2, scale: 0.05, limit: 0.42}
  little_yaw_tendon: {dac: 1, slot: 2, scale: 0.05, limit: 0.42}
  little_proximal_tendon: {dac: 2, slot: 2, scale: 0.05, limit: 0.42}
  little_medial_tendon: {dac: 3, slot: 2, scale: 0.05, limit: 0.42}
  thumb_t1_tendon: {dac: 0, slot: 3, scale: 0.05, limit: 0.42}
  thumb_t2_tendon: {dac: 1, slot: 3, scale: 0.05, limit: 0.42}
  thumb_t3_tendon: {dac: 2, slot: 3, scale: 0.05, limit: 0.42}
  thumb_medial_tendon: {dac: 3, slot: 3, scale: 0.05, limit: 0.42}
analog_inputs:                  # ASSUMED potentiometer pi/10 rad/V, load cell 10 N/V
  index_yaw_tendon_angle: {adc: 0, slot: 0, scale: 0.3141593, joint: index_yaw_tendon, field: position}
  index_yaw_tendon_tension: {adc: 4, slot: 0, scale: 10.0, joint: index_yaw_tendon, field: effort}
  index_proximal_tendon_angle: {adc: 1, slot: 0, scale: 0.3141593, joint: index_proximal_tendon, field: position}
  index_proximal_tendon_tension: {adc: 5, slot: 0, scale: 10.0, joint: index_proximal_tendon, field: effort}
  index_medial_tendon_angle: {adc: 2, slot: 0, scale: 0.3141593, joint: index_medial_tendon, field: position}
  index_medial_tendon_tension: {adc: 6, slot: 0, scale: 10.0, joint: index_medial_tendon, field: effort}
  index_distal_tendon_angle: {adc: 3, slot: 0, scale: 0.3141593, joint: index_distal_tendon, field: position}
  index_distal_tendon_tension: {adc: 7, slot: 0, scale: 10.0, joint: index_distal_tendon, field: effort}
  middle_proximal_tendon_angle: {adc: 0, slot: 1, scale: 0.3141593, joint: middle_proximal_tendon, field: position}
  middle_proximal_tendon_tension: {adc: 4, slot: 1, scale: 10.0, joint: middle_proximal_tendon, field: effort}
  middle_medial_tendon_angle: {adc: 1, slot: 1, scale: 0.3141593, joint: middle_medial_tendon, field: position}
  middle_medial_tendon_tension: {adc: 5, slot: 1, scale: 10.0, joint: middle_medial_tendon, field: effort}
  middle_distal_tendon_angle: {adc: 2, slot: 1, scale: 0.3141593, joint: middle_distal_tendon, field: position}
  middle_distal_tendon_tension: {adc: 6, slot: 1, scale: 10.0, joint: middle_distal_tendon, field: effort}
  ring_proximal_tendon_angle: {adc: 3, slot: 1, scale: 0.3141593, joint: ring_proximal_tendon, field: position}
  ring_proximal_tendon_tension: {adc: 7, slot: 1, scale: 10.0, joint: ring_proximal_tendon, field: effort}
  ring_medial_tendon_angle: {adc: 0, slot: 2, scale: 0.3141593, joint: ring_medial_tendon, field: position}
  ring_medial_tendon_tension: {adc: 4, slot: 2, scale: 10.0, joint: ring_medial_tendon, field: effort}
  little_yaw_tendon_angle: {adc: 1, slot: 2, scale: 0.3141593, joint: little_yaw_tendon, field: position}
  little_yaw_tendon_tension: {adc: 5, slot: 2, scale: 10.0, joint: little_yaw_tendon, field: effort}
  little_proximal_tendon_angle: {adc: 2, slot: 2, scale: 0.3141593, joint: little_proximal_tendon, field: position}
  little_proximal_tendon_tension: {adc: 6, slot: 2, scale: 10.0, joint: little_proximal_tendon, field: effort}
  little_medial_tendon_angle: {adc: 3, slot: 2, scale: 0.3141593, joint: little_medial_tendon, field: position}
  little_medial_tendon_tension: {adc: 7, slot: 2, scale: 10.0, joint: little_medial_tendon, field: effort}
  thumb_t1_tendon_angle: {adc: 0, slot: 3, scale: 0.3141593, joint: thumb_t1_tendon, field: position}
  thumb_t1_tendon_tension: {adc: 4, slot: 3, scale: 10.0, joint: thumb_t1_tendon, field: effort}
  thumb_t2_tendon_angle: {adc: 1, slot: 3, scale: 0.3141593, joint: thumb_t2_tendon, field: position}
  thumb_t2_tendon_tension: {adc: 5, slot: 3, scale: 10.0, joint: thumb_t2_tendon, field: effort}
  thumb_t3_tendon_angle: {adc: 2, slot: 3, scale: 0.3141593, joint: thumb_t3_tendon, field: position}
  thumb_t3_tendon_tension: {adc: 6, slot: 3, scale: 10.0, joint: thumb_t3_tendon, field: effort}
  thumb_medial_tendon_angle: {adc: 3, slot: 3, scale: 0.3141593, joint: thumb_medial_tendon, field: position}
  thumb_medial_tendon_tension: {adc: 7, slot: 3, scale: 10.0, joint: thumb_medial_tendon, field: effort}
