# The same UR5 scenario, observer and controller (ur5_table.yaml, its gains) on three plants:
# the native plant (Pinocchio's ABA, RK4, the table as a 1e4 N/m spring), the MuJoCo plant with the
# compliant table (a plate on the same spring, touched through a near-rigid frictionless contact) and
# the MuJoCo plant with a rigid table (MuJoCo's default contact, Coulomb friction mu = 0.5).
# Needs the mujoco extra (pip install 'hpf_pin[mujoco]').
# Run: hpf-pin compare configs/compare_plants_ur5.yaml --out runs/plants_ur5
# docs/plants.md gives the table and what differs and why.

extends: ur5_table.yaml
name: compare_plants_ur5
description: "ur5_table on the native plant, the MuJoCo plant's compliant table and its rigid table with friction"

runs:
  - name: native
    description: "Pinocchio's ABA and RK4; the table a 1e4 N/m spring without friction"
  - name: mujoco_compliant
    description: "MuJoCo; the table a plate on the same spring, a frictionless near-rigid touch"
    plant: {engine: mujoco, contact: compliant}
  - name: mujoco_rigid
    description: "MuJoCo; a fixed table, MuJoCo's default contact, Coulomb friction mu = 0.5"
    plant: {engine: mujoco, contact: rigid, mu: 0.5}
