# Robustness to the nominal model's mass and centre-of-mass errors: the three methods of the
# paper's Case 1 (HGO + IHPFC, HGO + NNBRHFPC, NNO + HPFTC; see paper_case1.yaml for their
# gains) on the paper's two-link arm, with the nominal model drawn at random around the
# actual one: each link's mass off by up to +-30 % and its centre of mass moved by up to
# +-30 % of the link's length along it. The same 40 draws for every method (common random
# numbers). Run: hpf-pin sweep configs/study_mass_error.yaml --out runs/study_mass_error
#
# The paper's own nominal model (m1 = 8, m2 = 4, l1 = 1.1, l2 = 0.9) is replaced here by the
# actual arm with the drawn errors: its absolute values are cleared (null), its kinematics
# are the actual ones, and the errors are scales and shifts of the actual parameters.

extends: paper_case1.yaml
name: study_mass_error
description: "HPFTC, IHPFC and NNBRHFPC under random nominal mass and centre-of-mass errors of up to 30 %"

nominal:
  links:
    link1: {mass: null, com: null, mass_scale: 1.0, com_shift: [0, 0, 0]}   # actual: 10 kg at x = 1 m
    link2: {mass: null, com: null, mass_scale: 1.0, com_shift: [0, 0, 0]}   # actual: 8 kg at x = 1 m
  joints:
    joint2: {xyz: null}
    ee_joint: {xyz: null}

sweep:
  sample:
    nominal.links.link1.mass_scale: uniform(0.7, 1.3)      # [-] m1_nominal / m1
    nominal.links.link2.mass_scale: uniform(0.7, 1.3)      # [-]
    nominal.links.link1.com_shift.0: uniform(-0.3, 0.3)    # [m] along link 1 (length 1 m)
    nominal.links.link2.com_shift.0: uniform(-0.3, 0.3)    # [m] along link 2 (length 1 m)
  samples: 40
  seed: 1
