# The UB Hand 3 graph (thesis chapter 2) in ros__parameters form: start each node with
#   ros2 run <pkg> <exe> --ros-args --params-file config/ub_hand.yaml
# (scripts/dlr_graph.sh --config config/ub_hand.yaml does so). Paths are relative to the
# repository root. The hand description is the packaged ub_hand3.yaml unless a node's
# description_file (hand_files for the kinematics task) names another.
/**:
  ros__parameters:
    use_sim_time: true

plant:
  ros__parameters:
    device: ub_hand
    channel_map: config/ub_hand_channels.yaml
    mode: lockstep
    substeps: 12                  # RK4 steps per 1 ms (tendon mode 2e4 rad/s: h*lambda = 1.7)
    # An object for the fingertip pads: a cylinder in the hand frame [point of its axis
    # (3) [m], axis direction (3), radius [m]]; left out = free air (the grasp sequence then
    # shows the tracking alone). A bottle across the palm that the closing index, middle
    # and ring fingers meet:
    # contact_cylinder: [0.132, 0.0, 0.047, 0.0, 1.0, 0.0, 0.046]
    pad_stiffness: 2000.0         # fingertip soft pad [N/m]
    pad_damping: 5.0              # [N s/m]

daq_bridge:
  ros__parameters:
    backend: sim
    channel_map: config/ub_hand_channels.yaml
    command_timeout: 0.005

kinematics:
  ros__parameters:
    device: ub_hand
    hand_files: [""]              # one entry per hand; "" = the packaged UB Hand 3
    hand_prefixes: [""]
    mode: joint                   # joint | fingertip | impedance
    period: 0.004
    pretension: 0.5               # least tendon tension of any set-point [N]

joint_control:
  ros__parameters:
    controller: hand              # one controller per tendon motor
    hand:
      # One each of pid | friction_compensation | optimal_tension, in the order of the
      # description's tendons; [""] = pid for all. The thumb's hinge has 3 tendons for 2
      # axes: t1 and t2 hold its position, t3 its tension (the null space), or the three
      # position loops fight over it and one goes slack.
      actuator_controllers: [pid, pid, pid, pid, pid, pid, pid, pid, pid, pid, pid, pid,
                             pid, pid, friction_compensation, pid]
      refresh_period: 0.004       # each motor is read and written every 4 ms (multiplexer)
      kp: 0.5                     # [N m/rad] on the motor angle
      ki: 0.0
      kd: 0.01                    # [N m s/rad]
      derivative_time: 0.008      # [s]
      compensation: setpoint      # eq. (5.39) with the static tendon tension

trajectory:
  ros__parameters:
    trajectory_file: config/ub_hand_grasp.yaml
    channels: [""]                # the file's channels
    period: 0.004

supervisor:
  ros__parameters:
    device: ub_hand               # tension <= 70 N, no slack tendon, motor angles in range
    streams: [motor_states, motor_command, actuator_setpoint, setpoint]
    # motor_states: each motor is read every 4 ms (one slot a cycle), the stream every 1 ms
    timeouts: [0.0025, 0.0025, 0.0105, 0.0105]
    effort_limit: 0.42            # motor torque for 70 N on the 6 mm pulley [N m]
    slack_tension: 0.1            # a taut tendon below 0.1 N is slack [N]

recorder:
  ros__parameters:
    metadata_file: config/ub_hand.yaml

robot_state:                      # robot_description and joint_states by the URDF's names
  ros__parameters:
    device: ub_hand               # the joints estimated from the motors and tensions
    period: 0.004
