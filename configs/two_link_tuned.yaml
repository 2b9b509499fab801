# The paper's Sect. 5 scenario (robot, nominal model, environment, task, gains K1, K2,
# K_pp, K_fp, K_d, rho unchanged, from paper_two_link.yaml), tuned in three places:
# - RBF width 3 instead of 0.5, so the networks activate at the operating point
#   q ~ (1.1, -1.8) (ERRATA 17: with width 0.5 every activation is below 1e-6);
# - gamma (= Gamma^-1) 500 instead of 5 in both weight laws;
# - boundary layers sat(x/phi) for sgn, phi_o = 1e-3 rad, phi_c = 1e-2 rad/s.
extends: paper_two_link.yaml
name: two_link_tuned
description: NNO + HPFTC on the paper's two-link arm, wall at x = 1 m, tuned RBF width, learning rates and boundary layers

observer:
  gamma: 500.0                         # Gamma_o^-1 (paper: 5)
  robust: {type: sat, phi: 1.0e-3}     # [rad] boundary layer on x~1
  rbf: {width: 3.0}                    # the paper's diagonal layout, 20 nodes on [-5, 5]

controller:
  gamma: 500.0                         # Gamma_c^-1 (paper: 5)
  robust: {type: sat, phi: 1.0e-2}     # [rad/s] boundary layer on s^
  rbf: {width: 3.0}
