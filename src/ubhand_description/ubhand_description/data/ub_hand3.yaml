# The UB Hand 3 (thesis chapter 2), SI units: the one source of the hand's description,
# its URDF, the hand plant and the kinematics task.
#
# Thesis values: Table 2.1 (mobility), R = 6 mm (h = R theta_m, 2.2.3), 70 N per tendon and
# 0.36 s to close a finger joint (2.5), the 0-90 degree joint range of the hinges (2.2.2),
# the sheath friction coefficient (Table 7.2). Everything marked ASSUMED is not in the
# thesis and was chosen here: finger dimensions of a human hand (Fig. 2.1b compares the two),
# hinge geometry, stiffness and inertia, motor, tendon and sheath routing.
#
# Frames (right hand): hand frame at the carpal frame, x towards the fingertips, z out of
# the palm on the grasp side, y = z cross x (towards the thumb). Each finger's base frame
# is placed by xyz [m] and rpy [rad] (fixed axes x, y, z); its joints follow the standard
# Denavit-Hartenberg convention A_i = Rz(theta_i + theta) Tz(d) Tx(a) Rx(alpha), with
# dh: [a, alpha, d, theta] [m, rad, m, rad]; the fingertip is the last frame's origin.
# With base z along the palm normal and alpha_1 = pi/2, positive flexion bends towards +z.
#
# Joint mobility (Table 2.1): A actuated by its own tendon, L locked (held at 0), C coupled
# with the medial joint (q = ratio * q_medial), A3 one axis of the thumb's 2-d.o.f. hinge
# driven by 3 tendons together. Tendons pull only (single-acting, 2.2.3); the hinge spring
# returns the joint. A tendon's bending angle is phi = sum(weight * q) over the joints it
# spans, and eq. (2.1) gives its displacement at the joint: h = h0 - sqrt(r^2 + d^2 -
# 2 r d cos(theta0 - phi)). h0 here is the chord at phi = 0, so h = 0 at the zero joint
# position, which is the motors' zero.
name: ub_hand3
actuation:
  pulley_radius: 0.006           # R [m] (2.2.3)
  tendon_force_max: 70.0         # [N] (2.5)
  closing_time: 0.36             # [s] to close a finger joint through 90 degrees (2.5)
  motor_stall_force: 90.0        # ASSUMED Hitec HS-475HB, 0.54 N m / R [N]
  motor_no_load_speed: 0.035     # ASSUMED HS-475HB, 5.8 rad/s * R [m/s]
  motor_mass: 2.0                # ASSUMED rotor and gearbox inertia at the tendon, J_m / R^2 [kg]:
                                 # mechanical time constant m v0 / F_s = 0.8 ms
  motor_damping: 1.0             # ASSUMED [N s/m]
tendon:                          # three-mass transmission of each tendon, eq. (3.17)-(3.20)
  stiffness: 1.0e+5              # ASSUMED each half of the tendon [N/m] ("inelastic tendons", 2.2.3)
  mass: 5.0e-4                   # ASSUMED tendon macro element [kg] (0.5 m of 1 mm^2 tendon)
  damping: 0.05                  # ASSUMED tendon-sheath viscous friction [N s/m]
  friction: 0.1186               # mu (Table 7.2)
  bristle_stiffness: 1.5e+4      # Dahl sigma [N/m] (Table 7.2's K_b times 15)
hinge_defaults:                  # each joint's spring, eq. (2.5), unless the joint overrides
  stiffness: 0.06                # ASSUMED K_e [N m/rad]: 0.094 N m holds 90 degrees
  damping: 0.0015                # ASSUMED [N m s/rad]
  inertia: 4.0e-6                # ASSUMED phalanx inertia about the hinge [kg m^2]
  limit_stiffness: 2.0           # ASSUMED stop beyond the range [N m/rad]
tendon_defaults:                 # each tendon's eq. (2.1) and routing, unless it overrides
  r: 0.006                       # ASSUMED [m] (Fig. 2.10)
  d: 0.007                       # ASSUMED [m]
  theta0: 1.8                    # ASSUMED [rad]: theta0 > 90 degrees keeps (2.1) monotonic
  h0: 0.0102022                  # chord at phi = 0 [m]
  sheath_angle: 1.5708           # ASSUMED total bending of the sheath, forearm to finger [rad]
fingers:
  index:
    base: {xyz: [0.090, 0.025, 0.0], rpy: [0.0, 0.0, 0.05]}
    joints:
      yaw:      {mobility: A, dh: [0.0, 1.5708, 0.0, 0.0], range: [0.0, 0.35]}
      proximal: {mobility: A, dh: [0.045, 0.0, 0.0, 0.0], range: [0.0, 1.5708]}
      medial:   {mobility: A, dh: [0.025, 0.0, 0.0, 0.0], range: [0.0, 1.5708]}
      distal:   {mobility: A, dh: [0.020, 0.0, 0.0, 0.0], range: [0.0, 1.5708]}
    tendons:
      yaw:      {weights: {yaw: 1.0}}
      proximal: {weights: {proximal: 1.0}}
      medial:   {weights: {medial: 1.0}}
      distal:   {weights: {distal: 1.0}}
  middle:
    base: {xyz: [0.095, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    joints:
      yaw:      {mobility: L, dh: [0.0, 1.5708, 0.0, 0.0], range: [0.0, 0.0]}
      proximal: {mobility: A, dh: [0.048, 0.0, 0.0, 0.0], range: [0.0, 1.5708]}
      medial:   {mobility: A, dh: [0.028, 0.0, 0.0, 0.0], range: [0.0, 1.5708]}
      distal:   {mobility: A, dh: [0.021, 0.0, 0.0, 0.0], range: [0.0, 1.5708]}
    tendons:
      proximal: {weights: {proximal: 1.0}}
      medial:   {weights: {medial: 1.0}}
      distal:   {weights: {distal: 1.0}}
  ring:
    base: {xyz: [0.090, -0.022, 0.0], rpy: [0.0, 0.0, -0.05]}
    joints:
      yaw:      {mobility: L, dh: [0.0, 1.5708, 0.0, 0.0], range: [0.0, 0.0]}
      proximal: {mobility: A, dh: [0.045, 0.0, 0.0, 0.0], range: [0.0, 1.5708]}
      medial:   {mobility: A, dh: [0.027, 0.0, 0.0, 0.0], range: [0.0, 1.5708]}
      distal:   {mobility: C, dh: [0.020, 0.0, 0.0, 0.0], range: [0.0, 1.5708],
                 coupled_to: medial, ratio: 1.0}
    tendons:
      proximal: {weights: {proximal: 1.0}}
      medial:   {weights: {medial: 1.0}}
  little:
    base: {xyz: [0.080, -0.042, 0.0], rpy: [0.0, 0.0, -0.12]}
    joints:
      yaw:      {mobility: A, dh: [0.0, 1.5708, 0.0, 0.0], range: [0.0, 0.35]}
      proximal: {mobility: A, dh: [0.035, 0.0, 0.0, 0.0], range: [0.0, 1.5708]}
      medial:   {mobility: A, dh: [0.020, 0.0, 0.0, 0.0], range: [0.0, 1.5708]}
      distal:   {mobility: C, dh: [0.018, 0.0, 0.0, 0.0], range: [0.0, 1.5708],
                 coupled_to: medial, ratio: 1.0}
    tendons:
      yaw:      {weights: {yaw: 1.0}}
      proximal: {weights: {proximal: 1.0}}
      medial:   {weights: {medial: 1.0}}
  thumb:
    # The helicoidal 2-d.o.f. hinge (Fig. 2.6b) as two intersecting axes (rotation, then
    # flexion); its 3 tendons sit at 30, 150 and 270 degrees around it, so weights are
    # (cos, sin) of those angles and any bending direction has a pulling combination.
    base: {xyz: [0.020, 0.035, 0.010], rpy: [0.5, 0.0, 0.9]}
    joints:
      rotation: {mobility: A3, dh: [0.0, 1.5708, 0.0, 0.0], range: [-0.5, 0.5]}
      flexion:  {mobility: A3, dh: [0.040, 0.0, 0.0, 0.0], range: [0.0, 1.2]}
      medial:   {mobility: A, dh: [0.032, 0.0, 0.0, 0.0], range: [0.0, 1.5708]}
      distal:   {mobility: C, dh: [0.025, 0.0, 0.0, 0.0], range: [0.0, 1.5708],
                 coupled_to: medial, ratio: 1.0}
    tendons:
      t1:     {weights: {rotation: 0.8660, flexion: 0.5}, sheath_angle: 2.0}
      t2:     {weights: {rotation: -0.8660, flexion: 0.5}, sheath_angle: 2.0}
      t3:     {weights: {rotation: 0.0, flexion: -1.0}, sheath_angle: 2.0}
      medial: {weights: {medial: 1.0}, sheath_angle: 2.0}
