# The DLR antagonistic variable-stiffness joint standing vertical, for the identification of
# its elements (thesis 5.6, Fig. 5.9: gravity is the known load). Otherwise the packaged
# description, src/ubhand_description/ubhand_description/data/dlr_joint.yaml; SI units.
# Mechanics: Table 5.1. Elastic elements (eq. (5.2), Hunt-Crossley): Table 5.3 (online
# identification, the defaults) and Table 5.2 (offline identification, for reference).
# Entries marked ASSUMPTION are not given in the thesis and were chosen for this project.
mechanics:                 # Table 5.1
  J_j: 1.15e-2             # joint inertia [kg m^2]
  b_j: 0.001               # joint viscous friction [N m s/rad] (printed as N s/m)
  r_j: 0.0355              # joint pulley radius [m]
  m_j: 0.541               # joint (link) mass [kg]
  l_c: 0.085               # link centre of mass distance [m]
  l: 0.3                   # link length [m]
  J_m: 6.6e-5              # motor inertia [kg m^2]
  b_m: 0.00462             # motor viscous friction [N m s/rad] (printed as N s/m)
  r_m: 0.00755             # motor pulley radius [m]
  K_m: 0.106               # motor torque constant [N m/A]
  g: 9.81                  # gravity on the link [m/s^2]: the joint stands vertical, theta = 0 hanging down
  backdrive: 1.0           # share of the element torque the motor feels: 1 direct drive (the DLR test bed), 0 a self-locking gear (5.4.1)
elastic:                   # Table 5.3, online identification
  k: 14.732                # stiffness coefficient [N]
  b: 99.710                # damping coefficient [N s/m]
  gamma: 1211.9            # exponential factor [1/m]
elastic_offline:           # Table 5.2, offline identification (spread: k, b ~10 %, gamma ~1 %)
  k: 14.229
  b: 98.476
  gamma: 1209.5
limits:
  theta_max: 1.5708        # ASSUMPTION: joint range +-pi/2 [rad]
  motor_torque_max: 1.0    # ASSUMPTION: +-1 N m (a +-10 A amplifier times K_m = 1.06 N m, derated)
  stiffness_max: 300.0     # ASSUMPTION: element force k (S/S0 - 1) ~ 83 N at the top [N m/rad]
  stiffness_threshold: 5.0 # S_T of eq. (5.31) [N m/rad], keeps both elements preloaded
# Sensor and amplifier scaling is wiring, not mechanics: it lives in the channel map
# (config/dlr_joint_channels.yaml) that the DAQ bridge and the virtual board share.
