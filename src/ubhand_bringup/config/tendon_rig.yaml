# The tendon-sheath rig (thesis Fig. 3.13) driven by the same graph: output-tension
# control through a sheath with friction. Start nodes as for the DLR joint, with
#   --ros-args --params-file config/tendon_rig.yaml
/**:
  ros__parameters:
    use_sim_time: true

plant:
  ros__parameters:
    device: tendon_rig
    tendon_model: three_mass      # three_mass | lumped (n = 15, Table 7.2)
    channel_map: config/tendon_rig_channels.yaml
    mode: lockstep
    initial_tension: 2.0          # preload at rest [N]
    load_force: 0.0

daq_bridge:
  ros__parameters:
    backend: sim
    channel_map: config/tendon_rig_channels.yaml

kinematics:
  ros__parameters:
    device: tendon_rig

joint_control:
  ros__parameters:
    controller: optimal_tension   # optimal_tension | friction_compensation
    actuators: [x_act]
    torque_limit: 50.0            # actuator force limit [N]
    optimal_tension:
      load_joint: x_load
      control_weight: 0.2         # D2 of (3.31)
    friction_compensation:
      load_joint: x_load
      boundary_layer: 0.2         # e_th of (3.26) [N]
      friction_overestimate: 1.2

trajectory:
  ros__parameters:
    trajectory_file: config/tendon_rig_trajectory.yaml
    channels: [tension]

supervisor:
  ros__parameters:
    streams: [motor_states, motor_command, actuator_setpoint, setpoint]
    timeouts: [0.0025, 0.0025, 0.0105, 0.0105]
    effort_limit: 50.0

recorder:
  ros__parameters:
    metadata_file: config/tendon_rig.yaml
