# The DLR joint's identification run (thesis 5.6, Fig. 5.9), in ros__parameters form: the
# joint standing vertical (config/dlr_joint_vertical.yaml), its link pulled up against
# gravity by the alpha motor alone, position-servoed over config/dlr_pull_up_trajectory.yaml,
# the beta element backed off and slack; element_identification estimates the alpha
# element online (5.6.2), and `dlr_identify` finds it offline from the recording (5.6.1).
#   ros2 run <pkg> <exe> --ros-args --params-file config/dlr_pull_up.yaml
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
    description_file: config/dlr_joint_vertical.yaml
    initial_positions: [-0.129, 0.62, -6.0]   # at rest: alpha's element at the least pretension (1.64 N), beta's slack

daq_bridge:
  ros__parameters:
    backend: sim
    description_file: config/dlr_joint_vertical.yaml
    channel_map: config/dlr_joint_channels.yaml
    command_timeout: 0.005
    require_enable: true
    safe_state: dlr_pretension    # disabled: each motor holds the least pretension (S_T), or zero on a slack element

kinematics:
  ros__parameters:
    device: dlr_joint
    description_file: config/dlr_joint_vertical.yaml
    period: 0.004
    dlr_setpoints: motors         # alpha and beta passed through: no joint set-point has beta slack

joint_control:
  ros__parameters:
    actuators: [alpha, beta]
    actuator_pid:                 # the default controller's group
      kp: 20.0                    # [N m/rad]; motor servo ~550 rad/s, well inside 1 kHz
      ki: 0.0                     # (5.39) assumes no integral action
      kd: 0.03                    # [N m s/rad]
      derivative_time: 0.002      # N of eq. (5.26) [s]; filter bandwidth 500 rad/s
      compensation: none          # the thesis's PD position servo of the motor

trajectory:
  ros__parameters:
    trajectory_file: config/dlr_pull_up_trajectory.yaml
    channels: [alpha, beta]
    period: 0.004

supervisor:
  ros__parameters:
    description_file: config/dlr_joint_vertical.yaml
    streams: [motor_states, motor_command, actuator_setpoint, setpoint]
    timeouts: [0.0025, 0.0025, 0.0105, 0.0105]
    check_period: 0.001

recorder:
  ros__parameters:
    output: ""                    # '' = runs/run-<time>.mcap
    metadata_file: config/dlr_pull_up.yaml

robot_state:                      # robot_description and joint_states by the URDF's names
  ros__parameters:
    device: dlr_joint
    description_file: config/dlr_joint_vertical.yaml
    period: 0.004                 # joint_states every 4 ms of readings (for rviz, not control)

element_identification:           # the online identification (5.6.2): element_estimate
  ros__parameters:
    description_file: config/dlr_joint_vertical.yaml
    element: alpha
    method: two_stage             # the thesis's two recursive least squares
    # initial: [k, b, gamma]      # where to start; default the description's offline values (Table 5.2)
    window: 41                    # smoothing of the force read at the motor [samples]
    start: 1.0                    # [s] after the enable, as the thesis (pretension set up)
    forgetting_factor: 0.9999     # a memory of some 10 s: b is seen only in the fast moves
