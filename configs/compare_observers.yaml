# Observer comparison with one controller: every observer drives the paper's HPFTC
# (paper gains), so differences are the observer's alone. It separates what Case 1
# mixes (there the HGO runs with IHPFC and NNBRHFPC, the NNO with HPFTC).
# Run: hpf-pin compare configs/compare_observers.yaml --out runs/observers
#
# ORACLE: the plant's true velocity (the controller's own error). FD: finite
# difference through a 50 Hz first-order low-pass. HGO: the Case 1 reconstruction
# (alpha1 = 3, alpha2 = 2, eps = 0.002, no model term; see paper_case1.yaml).

name: compare_observers
description: "Observers compared under one controller (HPFTC, paper gains): oracle, finite difference, HGO, NNO"

robot:
  urdf: ../robots/two_link.urdf        # actual arm: m1 = 10, m2 = 8, l1 = l2 = 1
  ee_frame: ee
  gravity: [0, -9.8, 0]                # [m/s^2]; x towards the wall, y up
  task_axes: [x, y]                    # m = 2
  q0: [pi/3, -2*pi/3]                  # [rad]; the tip starts at (1, 0), on the wall
  v0: [0, 0]                           # [rad/s]

nominal:                               # m1 = 8, m2 = 4, l1 = 1.1, l2 = 0.9
  links:
    link1: {mass: 8.0, com: [1.1, 0, 0]}
    link2: {mass: 4.0, com: [0.9, 0, 0]}
  joints:
    joint2: {xyz: [1.1, 0, 0]}
    ee_joint: {xyz: [0.9, 0, 0]}

environment:                           # F = k (X_x - 1), k = 2000 N/m, force along x
  type: plane
  point: [1.0, 0.0]                    # [m]
  normal: [1.0, 0.0]                   # pushing direction
  stiffness: 2000.0                    # [N/m]
  unilateral: true

plant:
  viscous: [5.0, 3.0]                  # F_n = [5 dq1, 3 dq2] [N m] (ERRATA 6)
  disturbance:                         # tau_d = [-3 cos 5t, 3 sin 5t] [N m]
    - {type: sine, amplitude: -3.0, omega: 5.0, phase: pi/2}
    - {type: sine, amplitude: 3.0, omega: 5.0}
  substeps: 4
  integrator: rk4

task:
  force:                               # Eq. (62): triangle 20 N <-> 24 N, period 2 s
    - {type: triangle, low: 20.0, high: 24.0, period: 2.0}
  position:                            # X_d; only the K- (y) part is tracked
    - {type: constant, value: 1.0}
    - {type: exp_rise, amplitude: 1.5, rate: 1.0}   # X_yd = 1.5 (1 - e^-t) [m]

observer:
  type: nno
  K1: 10.0
  K2: 400.0
  gamma: 5.0                           # Gamma_o^-1; the paper's Gamma_Wo = 0.2 I (ERRATA 10)
  psi_M: 1.0e-8
  rho: 50.0
  robust: {type: sign}
  rbf: {layout: diagonal, nodes: 20, range: [-5, 5], width: 0.5}
  integrator: semi_implicit            # explicit Euler rings at 1 kHz (ERRATA 15)
  q_hat0: [pi/3, -2*pi/3]
  v_hat0: [0, 0]

controller:
  type: hpftc
  K_pp: 25.0
  K_fp: 100.0
  K_d: 200.0
  gamma: 5.0                           # Gamma_c^-1; the paper's Gamma_Wc = 0.2 I
  rho: 50.0
  robust: {type: sign}
  rbf: {layout: diagonal, nodes: 20, range: [-5, 5], width: 0.5}

simulation:
  duration: 10.0                       # [s]
  dt: 0.001                            # [s] control period
  settle_time: 2.0                     # metrics window t >= 2 s
  controller_kinematics: actual        # X and J known (ERRATA 12)

runs:
  - name: ORACLE+HPFTC
    observer: {type: oracle}
  - name: FD+HPFTC
    observer: {type: fd, cutoff: 50.0}  # [Hz]
  - name: HGO+HPFTC
    observer: {type: hgo, alpha1: 3.0, alpha2: 2.0, eps: 0.002, model_term: false}
  - name: NNO+HPFTC                    # the paper's observer: the shared one
