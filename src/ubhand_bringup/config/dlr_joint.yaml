# The DLR antagonistic joint graph, in ros__parameters form: pass it to every node with
#   ros2 run <pkg> <exe> --ros-args --params-file config/dlr_joint.yaml
# Paths are relative to the directory the nodes are started from (the repository root).
/**:
  ros__parameters:
    use_sim_time: true            # lockstep: the plant owns /clock; false for realtime

plant:
  ros__parameters:
    device: dlr_joint
    channel_map: config/dlr_joint_channels.yaml
    mode: lockstep                # lockstep | realtime
    substeps: 4                   # RK4 steps per 1 ms (fastest mode ~600 1/s: h*lambda < 0.2)
    initial_positions: [0.0, 0.0, 0.0]

daq_bridge:
  ros__parameters:
    backend: sim
    channel_map: config/dlr_joint_channels.yaml
    command_timeout: 0.005
    require_enable: true
    safe_state: dlr_pretension    # disabled: each motor holds the least pretension (S_T), or zero on a slack element

kinematics:
  ros__parameters:
    device: dlr_joint
    period: 0.004
    load_torque: 0.0
    stiffness_threshold: 5.0      # S_T of eq. (5.31) [N m/rad]

joint_control:
  ros__parameters:
    actuators: [alpha, beta]
    actuator_pid:                 # the default controller's group
      kp: 20.0                    # [N m/rad]; motor servo ~550 rad/s, well inside 1 kHz
      ki: 0.0                     # (5.39) assumes no integral action
      kd: 0.05                    # [N m s/rad]
      derivative_time: 0.002      # N of eq. (5.26) [s]; filter bandwidth 500 rad/s
      compensation: setpoint      # eq. (5.39)

trajectory:
  ros__parameters:
    trajectory_file: config/dlr_trajectory.yaml
    channels: [theta, stiffness]
    period: 0.004

supervisor:
  ros__parameters:
    streams: [motor_states, motor_command, actuator_setpoint, setpoint]
    timeouts: [0.0025, 0.0025, 0.0105, 0.0105]
    check_period: 0.001

recorder:
  ros__parameters:
    output: ""                    # '' = runs/run-<time>.mcap
    metadata_file: config/dlr_joint.yaml

robot_state:                      # robot_description and joint_states by the URDF's names
  ros__parameters:
    device: dlr_joint
    period: 0.004                 # joint_states every 4 ms of readings (for rviz, not control)
