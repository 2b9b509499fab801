# Which observer, for which sensors, on a UR5 pressing on a table (ur5_table.yaml): oracle, finite
# difference (FD), HGO and NNO, each driving HPFTC with `auto` gains (docs/gains.md), under exact sensors
# (the ideal profile) and the four sensor profiles of configs/sensors/, each at its own control period
# (simulation.dt: profile), with 0, 1 and 2 periods of actuator delay (sensors.actuator.delay replaces
# the profile's own). 4 runs x 5 profiles x 3 delays = 60 runs. Results, tables and figures:
# docs/sensors.md, "Which observer, for which sensors".
# Run: hpf-pin sweep configs/study_sensors_ur5.yaml --workers 2 --out runs/study_sensors_ur5
#
# The HGO has no `auto` eps, so a number stands for it (the auto controller counts the HGO's lag,
# eps alpha1 / alpha2). The HGO is the auto NNO without its network and robust term: the same model term
# M0^-1 (tau - tau_e - C0 v^ - G0) and the same error dynamics at 1 kHz, s^2 + (alpha1/eps) s + alpha2/eps^2
# = s^2 + K1 s + K2 (K1 = 2 ZETA w_o, K2 = w_o^2, w_o = C_O / dt = 300 rad/s): alpha1 = 1.4, alpha2 = 1,
# eps = 1/300 s, one eps for both periods (dt alpha1 / eps = 0.84 at 2 ms). Without the model term it
# lags by about eps alpha1 / alpha2 = 4.7 ms behind a 300 rad/s damping loop: with exact sensors the UR5
# diverges.

extends: ur5_table.yaml
name: study_sensors_ur5
description: "Oracle, FD, HGO and NNO under HPFTC (auto gains) on a UR5 through exact sensors and four sensor profiles, with 0-2 periods of actuator delay"

sensors: {profile: ideal}              # swept below

simulation:
  duration: 10.0                       # [s]; the metrics window is t >= contact + 2 s
  dt: profile                          # each profile's own control period (its simulation_dt)

observer:                              # the NNO with every model-dependent gain `auto`, as hpf-pin init writes
  type: nno
  K1: auto
  K2: auto
  gamma: 50.0                          # Gamma_o^-1, ur5_table.yaml's
  psi_M: 1.0e-8
  rho: auto
  robust: {type: sat, phi: auto}
  rbf: &auto_rbf {layout: ranges, nodes: 20, width: 0.5, q_ranges: auto, v_range: auto}
  integrator: semi_implicit
  innovation: current

controller:                            # HPFTC with every model-dependent gain `auto`
  type: hpftc
  K_pp: auto
  K_fp: auto
  K_d: auto
  gamma: 50.0                          # Gamma_c^-1, ur5_table.yaml's
  rho: auto
  robust: {type: sat, phi: auto}
  rbf: *auto_rbf
  K_np: auto

runs:
  - name: ORACLE.auto
    observer: {type: oracle}
  - name: FD.auto
    observer: {type: fd, cutoff: auto}  # bounded by the encoders' noise (docs/gains.md)
  - name: HGO.auto
    observer: {type: hgo, alpha1: 1.4, alpha2: 1.0, eps: 1/300, model_term: true}
  - name: NNO.auto                     # the shared observer and controller

sweep:
  set:
    sensors.profile: [ideal, franka, ati_ft, ur_eseries, hobby_servo]
    sensors.actuator.delay: [0, 1, 2]  # [periods]
  invalid: row                         # a run that does not build at a grid point: a failed row with the reason
