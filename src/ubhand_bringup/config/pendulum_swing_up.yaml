# The rotary inverted pendulum (thesis 7.4.3) swung up from hanging at rest and balanced, by
# the same graph as config/pendulum.yaml: the joint control task's pendulum_swing_up pumps
# energy through the arm, hands over to the LQR near the top and brings the arm back to
# its reference (config/pendulum_swing_up_trajectory.yaml: 0 rad, then 0.5 rad and back).
/**:
  ros__parameters:
    use_sim_time: true

plant:
  ros__parameters:
    device: pendulum
    channel_map: config/pendulum_channels.yaml
    mode: lockstep
    initial_positions: [0.0, 3.14159, 0.0]   # alpha, theta from upright: hanging down

daq_bridge:
  ros__parameters:
    backend: sim
    channel_map: config/pendulum_channels.yaml

kinematics:
  ros__parameters:
    device: pendulum

joint_control:
  ros__parameters:
    controller: pendulum_swing_up
    actuators: [v]
    pendulum_swing_up:
      lqr_q: [0.5, 50.0, 0.1, 0.5] # [alpha, theta, alpha', theta']: a soft arm weight, so
                                   # the catch, wherever the arm is, does not throw it
      lqr_r: 1.0
      pump_acceleration: 30.0      # [rad/s^2]
      energy_margin: 0.15          # [J] above the upright's
      arm_gains: [6.0, 2.5]        # the arm's centring while swinging [1/s^2, 1/s]
      catch_angle: 0.25            # [rad]
      release_angle: 0.6           # [rad]
      arm_return_rate: 1.0         # [rad/s]
    torque_limit: 10.0             # the amplifier's +-10 V

trajectory:
  ros__parameters:
    trajectory_file: config/pendulum_swing_up_trajectory.yaml
    channels: [alpha]

supervisor:
  ros__parameters:
    device: pendulum
    streams: [motor_states, motor_command, actuator_setpoint, setpoint]
    timeouts: [0.0025, 0.0025, 0.0105, 0.0105]
    effort_limit: 10.0             # [V]
    arm_range: 5.0                 # [rad]; the swing-up takes the arm up to 3.9 rad out
    pendulum_range: 0.0            # any angle: it starts hanging down

recorder:
  ros__parameters:
    metadata_file: config/pendulum_swing_up.yaml
