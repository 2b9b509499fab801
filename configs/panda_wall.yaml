# A Franka Panda (example-robot-data, 7 joints, redundant: n = 7 > m = 3) pressing on
# a vertical wall in front of it while its tool draws a circle on the wall. The paper's
# NNO + HPFTC; the four-dimensional null space holds the initial posture.
name: panda_wall
description: Panda presses 15 N on a wall (k = 1e4 N/m) and tracks a 5 cm circle at 0.2 Hz

robot:
  name: panda                          # example-robot-data's panda_description/urdf/panda.urdf
  ee_frame: panda_hand_tcp
  joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
  locked: {panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}   # fingers held half open [m]
  gravity: [0, 0, -9.81]
  task: position
  task_axes: [x, y, z]
  q0: [0, -pi/4, 0, -3*pi/4, 0, pi/2, pi/4]   # the "ready" pose: tool at (0.307, 0, 0.487)

nominal:                               # masses +-20 %, every centre of mass shifted by 1 cm
  all_links: {com_shift: [0.0, 0.0, 0.01]}
  links:
    panda_link1: {mass_scale: 1.2}
    panda_link2: {mass_scale: 0.8}
    panda_link3: {mass_scale: 1.2}
    panda_link4: {mass_scale: 0.8}
    panda_link5: {mass_scale: 1.2}
    panda_link6: {mass_scale: 0.8}
    panda_link7: {mass_scale: 1.2}
    panda_hand: {mass_scale: 0.8}

environment:                           # a wall 1 cm in front of the tool at q0
  type: plane
  point: [0.3169, 0.0, 0.4869]
  normal: [1, 0, 0]                    # the tool pushes along +x
  stiffness: 1.0e4                     # [N/m]
  unilateral: true

plant:                                 # the paper's forms; the wrist gets 0.2 N m (its last joint has 6.7e-3 kg m^2)
  viscous: [5.0, 5.0, 5.0, 5.0, 1.0, 1.0, 1.0]
  disturbance:
    - {type: sine, amplitude: -3.0, omega: 5.0, phase: pi/2}
    - {type: sine, amplitude: 3.0, omega: 5.0}
    - {type: sine, amplitude: -3.0, omega: 5.0, phase: pi/2}
    - {type: sine, amplitude: 3.0, omega: 5.0}
    - {type: sine, amplitude: -0.2, omega: 5.0, phase: pi/2}
    - {type: sine, amplitude: 0.2, omega: 5.0}
    - {type: sine, amplitude: -0.2, omega: 5.0, phase: pi/2}
  substeps: 2
  integrator: rk4

task:
  force:
    - {type: ramp, start: 0.0, end: 15.0, t0: 0.0, t1: 1.0}
  position:                            # x is force-controlled; a circle of radius 5 cm in y-z
    - {type: constant, value: 0.3169}
    - {type: sine, amplitude: 0.05, frequency: 0.2}
    - {type: sine, amplitude: 0.05, frequency: 0.2, phase: pi/2, offset: 0.4369}

observer:
  type: nno
  K1: 10.0
  K2: 400.0
  gamma: 50.0
  psi_M: 1.0e-8
  rho: [50, 50, 50, 50, 200, 200, 200]   # [rad/s^2]; the light wrist sees larger accelerations
  robust: {type: sat, phi: 1.0e-3}
  rbf: &rbf
    layout: ranges
    nodes: 20
    width: 0.5
    q_ranges: [[-1, 1], [-pi/4-1, -pi/4+1], [-1, 1], [-3*pi/4-1, -3*pi/4+1], [-1, 1], [pi/2-1, pi/2+1], [pi/4-1, pi/4+1]]
    v_range: [-1, 1]
  integrator: semi_implicit
  innovation: current

controller:
  type: hpftc
  K_pp: 50.0                           # twice the paper's: the redundant arm's steady position bias
                                       # is about J dtau / (K_d K_pp), 0.7 mm at 25, 0.26 mm at 50
  K_fp: 100.0
  # per joint, about 0.2 M0_ii / dt: the 6.7e-3 kg m^2 last joint takes 1.4 (the
  # paper's 200 would give K_d dt / M = 30)
  K_d: [100.0, 300.0, 200.0, 200.0, 8.0, 10.0, 1.4]
  gamma: 50.0
  rho: [10.0, 10.0, 10.0, 10.0, 2.0, 2.0, 0.5]
  robust: {type: sat, phi: 1.0e-2}
  rbf: *rbf
  damping: 1.0e-3                      # damped least squares for J+ [m]
  K_np: 5.0                            # hold the initial posture in the null space [1/s]

simulation:
  duration: 10.0
  dt: 0.001
  settle_time: 2.0
  settle_from: contact
  controller_kinematics: actual
  clip_torque: false
