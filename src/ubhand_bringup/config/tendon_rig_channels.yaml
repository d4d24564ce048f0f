# Wiring of the tendon-sheath rig of Fig. 3.13 to a Sensoray 626: actuator force on DAC 0,
# two potentiometers (actuator and load position) and two load cells (input and output
# tension) on the ADC, as in the thesis's COMEDI driver of the rig (7.5.2).
board: s626
sample_clock: {counter: 5, period: 0.001}
actuators:
  x_act: {dac: 0, scale: 5.0, limit: 50.0}      # ASSUMPTION: force amplifier 5 N/V
analog_inputs:
  x_act: {adc: 0, scale: 0.01, joint: x_act, field: position}    # potentiometer 10 mm/V
  x_load: {adc: 1, scale: 0.01, joint: x_load, field: position}
  t_in: {adc: 2, scale: 10.0, joint: x_act, field: effort}       # load cell 10 N/V
  t_out: {adc: 3, scale: 10.0, joint: x_load, field: effort}
