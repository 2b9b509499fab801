# The same Panda scenario, observer and controller (panda_wall.yaml, its gains) on three plants:
# the native plant (Pinocchio's ABA, RK4, the wall as a 1e4 N/m spring), the MuJoCo plant with the
# compliant wall (a plate on the same spring, touched through a near-rigid frictionless contact) and
# the MuJoCo plant with a rigid wall (MuJoCo's default contact, Coulomb friction mu = 0.5).
# Needs the mujoco extra (pip install 'hpf_pin[mujoco]').
# Run: hpf-pin compare configs/compare_plants_panda.yaml --out runs/plants_panda
# docs/plants.md gives the table and what differs and why.

extends: panda_wall.yaml
name: compare_plants_panda
description: "panda_wall on the native plant, the MuJoCo plant's compliant wall and its rigid wall with friction"

runs:
  - name: native
    description: "Pinocchio's ABA and RK4; the wall a 1e4 N/m spring without friction"
  - name: mujoco_compliant
    description: "MuJoCo; the wall a plate on the same spring, a frictionless near-rigid touch"
    plant: {engine: mujoco, contact: compliant}
  - name: mujoco_rigid
    description: "MuJoCo; a fixed wall, MuJoCo's default contact, Coulomb friction mu = 0.5"
    plant: {engine: mujoco, contact: rigid, mu: 0.5}
