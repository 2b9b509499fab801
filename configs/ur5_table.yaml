# A UR5 (example-robot-data) pressing on a horizontal table while its tool draws a
# circle in the table plane. Observer and controller are the paper's NNO + HPFTC; the
# gains differ from the two-link preset where the arm needs it (see the comments).
name: ur5_table
description: UR5 presses 20 N on a table (k = 1e4 N/m) and tracks a 5 cm circle at 0.2 Hz

robot:
  name: ur5                            # example-robot-data's ur_description/urdf/ur5_robot.urdf
  ee_frame: tool0                      # the flange frame; its z axis points down at q0
  gravity: [0, 0, -9.81]
  task: position
  task_axes: [x, y, z]                 # m = 3; the orientation is left to the null space
  q0: [0, -pi/2, pi/2, -pi/2, -pi/2, 0]  # tool0 at (0.487, 0.109, 0.432), pointing down
  v0: [0, 0, 0, 0, 0, 0]

nominal:                               # masses +-20 %, every centre of mass shifted by 1 cm
  all_links: {com_shift: [0.01, 0.0, 0.0]}
  links:
    shoulder_link: {mass_scale: 1.2}
    upper_arm_link: {mass_scale: 0.8}
    forearm_link: {mass_scale: 1.2}
    wrist_1_link: {mass_scale: 0.8}
    wrist_2_link: {mass_scale: 1.2}
    wrist_3_link: {mass_scale: 0.8}

environment:                           # the table, 2 cm below the tool at q0
  type: plane
  point: [0.4869, 0.1092, 0.4119]      # [m]
  normal: [0, 0, -1]                   # the tool pushes down
  stiffness: 1.0e4                     # [N/m]
  unilateral: true

plant:
  # viscous friction and a bounded disturbance of the paper's form, scaled to the
  # arm: the wrist joints get a fifth of the shoulder's (their effort limit is 28 N m)
  viscous: [5.0, 5.0, 3.0, 1.0, 1.0, 1.0]            # [N m s/rad]
  disturbance:                                       # [N m]
    - {type: sine, amplitude: -3.0, omega: 5.0, phase: pi/2}
    - {type: sine, amplitude: 3.0, omega: 5.0}
    - {type: sine, amplitude: -3.0, omega: 5.0, phase: pi/2}
    - {type: sine, amplitude: 0.6, omega: 5.0}
    - {type: sine, amplitude: -0.6, omega: 5.0, phase: pi/2}
    - {type: sine, amplitude: 0.6, omega: 5.0}
  substeps: 2
  integrator: rk4

task:
  force:                               # 20 N reached by a 1 s ramp, then held
    - {type: ramp, start: 0.0, end: 20.0, t0: 0.0, t1: 1.0}
  position:                            # a circle of radius 5 cm at 0.2 Hz through the start point
    - {type: sine, amplitude: 0.05, frequency: 0.2, phase: pi/2, offset: 0.4369}
    - {type: sine, amplitude: 0.05, frequency: 0.2, offset: 0.1092}
    - {type: constant, value: 0.4119}  # along the normal: force-controlled, not tracked

observer:
  type: nno
  K1: 10.0                             # the paper's; the observer's gains act on accelerations,
  K2: 400.0                            # so they do not depend on the arm's inertia
  gamma: 50.0                          # Gamma_o^-1
  psi_M: 1.0e-8
  rho: 50.0
  robust: {type: sat, phi: 1.0e-3}
  # 12 inputs: the paper's diagonal centres in [-5, 5] never activate here, so the
  # inputs are normalised over q0 +- 1 rad and +-1 rad/s
  rbf: &rbf
    layout: ranges
    nodes: 20
    width: 0.5
    q_ranges: [[-1, 1], [-pi/2-1, -pi/2+1], [pi/2-1, pi/2+1], [-pi/2-1, -pi/2+1], [-pi/2-1, -pi/2+1], [-1, 1]]
    v_range: [-1, 1]
  integrator: semi_implicit
  innovation: current                  # x~1 from the newest q; with "previous" this arm's loop oscillates

controller:
  type: hpftc
  K_pp: 25.0
  K_fp: 100.0
  # K_d per joint: the paper's single 200 on a 1.7e-2 kg m^2 wrist gives
  # K_d dt / M = 11.7 > 2 at 1 kHz and destabilises it; these keep K_d dt / M0_ii < 0.2
  K_d: [100.0, 200.0, 80.0, 20.0, 20.0, 2.0]
  gamma: 50.0                          # Gamma_c^-1
  rho: [10.0, 10.0, 10.0, 2.0, 2.0, 0.5]   # [N m]; the paper's 50 exceeds the wrist's limits
  robust: {type: sat, phi: 1.0e-2}
  rbf: *rbf
  K_np: 5.0                            # hold the initial posture in the null space [1/s]

simulation:
  duration: 10.0
  dt: 0.001
  settle_time: 2.0
  settle_from: contact                 # metrics over t >= contact + 2 s
  controller_kinematics: actual
  clip_torque: false                   # limits are reported; set true to clip to them
