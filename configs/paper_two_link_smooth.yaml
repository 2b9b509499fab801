# The paper's Sect. 5 scenario with one change: both robust terms use a boundary
# layer sat(x/phi) instead of sgn(x) (ERRATA 16). Everything else is the paper's,
# from paper_two_link.yaml.
extends: paper_two_link.yaml
name: paper_two_link_smooth
description: NNO + HPFTC on the paper's two-link arm, wall at x = 1 m, boundary-layer robust terms (ERRATA 16)

observer:
  robust: {type: sat, phi: 1.0e-3}     # [rad] boundary layer on x~1

controller:
  robust: {type: sat, phi: 1.0e-2}     # [rad/s] boundary layer on s^
