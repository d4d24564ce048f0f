# The rotary inverted pendulum (thesis 7.4) balanced by the same graph: plant behind the
# virtual Sensoray 626, the bridge, the LQR balance controller in the joint control task.
# It starts tilted (initial_positions: arm alpha, pendulum theta from upright [rad]) and is
# caught; the arm then follows config/pendulum_trajectory.yaml while the pendulum stays up.
/**:
  ros__parameters:
    use_sim_time: true

plant:
  ros__parameters:
    device: pendulum
    channel_map: config/pendulum_channels.yaml
    mode: lockstep
    initial_positions: [0.0, 0.1, 0.0]

daq_bridge:
  ros__parameters:
    backend: sim
    channel_map: config/pendulum_channels.yaml

kinematics:
  ros__parameters:
    device: pendulum

joint_control:
  ros__parameters:
    controller: pendulum_balance
    actuators: [v]
    pendulum_balance:
      lqr_q: [5.0, 50.0, 0.1, 0.5] # [alpha, theta, alpha', theta']
      lqr_r: 1.0
    torque_limit: 10.0             # the amplifier's +-10 V

trajectory:
  ros__parameters:
    trajectory_file: config/pendulum_trajectory.yaml
    channels: [alpha]

supervisor:
  ros__parameters:
    device: pendulum
    streams: [motor_states, motor_command, actuator_setpoint, setpoint]
    timeouts: [0.0025, 0.0025, 0.0105, 0.0105]
    effort_limit: 10.0             # [V]
    pendulum_range: 1.5708         # a balanced pendulum beyond 90 degrees has fallen: a fault

recorder:
  ros__parameters:
    metadata_file: config/pendulum.yaml
