# Which observer, for which sensors, on the paper's two-link arm: oracle, finite difference (FD), HGO and NNO,
# each driving HPFTC, once with `auto` gains (docs/gains.md) and once with the paper's gains
# (compare_observers.yaml), under exact sensors (the ideal profile) and the four sensor profiles of
# configs/sensors/, each at its own control period (simulation.dt: profile), with 0, 1 and 2 periods of
# actuator delay (sensors.actuator.delay replaces the profile's own).
# 8 runs x 5 profiles x 3 delays = 120 runs. Results, tables and figures: docs/sensors.md,
# "Which observer, for which sensors".
# Run:   hpf-pin sweep configs/study_sensors_two_link.yaml --workers 2 --out runs/study_sensors_two_link
# Table: python -m hpf_pin.study.pivot runs/study_sensors_two_link --runs ... (the commands in docs/sensors.md)
#
# The HGO has no `auto` eps, so a number stands for it (the auto controller counts the HGO's lag,
# eps alpha1 / alpha2). The HGO is the auto NNO without its network and robust term: the same model term
# M0^-1 (tau - tau_e - C0 v^ - G0) and the same error dynamics at 1 kHz, s^2 + (alpha1/eps) s + alpha2/eps^2
# = s^2 + K1 s + K2 (K1 = 2 ZETA w_o, K2 = w_o^2, w_o = C_O / dt = 300 rad/s): alpha1 = 1.4, alpha2 = 1,
# eps = 1/300 s, one eps for both periods (dt alpha1 / eps = 0.84 at 2 ms). Without the model term it
# lags by about eps alpha1 / alpha2 = 4.7 ms behind a 300 rad/s damping loop: with exact sensors the UR5
# diverges.
# The paper's HGO (eps = 0.002 s) does not discretise at 2 ms (dt alpha1 / eps = 3 >= 2): with
# sweep.invalid: row those runs are failed rows giving the reason.

extends: paper_two_link.yaml
name: study_sensors_two_link
description: "Oracle, FD, HGO and NNO under HPFTC (auto and paper gains) through exact sensors and four sensor profiles, with 0-2 periods of actuator delay"

plant:
  substeps: 4                          # RK4 steps per period, as compare_observers.yaml

sensors: {profile: ideal}              # swept below

simulation:
  duration: 10.0                       # [s]; the metrics window is t >= 2 s (settle_time)
  dt: profile                          # each profile's own control period (its simulation_dt)

runs:
  - name: ORACLE.auto
    observer: {type: oracle}
    controller: &auto_hpftc            # HPFTC with every model-dependent gain `auto`, as hpf-pin init writes
      type: hpftc
      K_pp: auto
      K_fp: auto
      K_d: auto
      gamma: 5.0                       # Gamma_c^-1, the paper's
      rho: auto
      robust: {type: sat, phi: auto}
      rbf: &auto_rbf {layout: ranges, nodes: 20, width: 0.5, q_ranges: auto, v_range: auto}
  - name: FD.auto
    observer: {type: fd, cutoff: auto}  # bounded by the encoders' noise (docs/gains.md)
    controller: *auto_hpftc
  - name: HGO.auto
    observer: {type: hgo, alpha1: 1.4, alpha2: 1.0, eps: 1/300, model_term: true}
    controller: *auto_hpftc
  - name: NNO.auto
    observer:                          # the NNO with every model-dependent gain `auto`, as hpf-pin init writes
      type: nno
      K1: auto
      K2: auto
      gamma: 5.0                       # Gamma_o^-1, the paper's
      psi_M: 1.0e-8
      rho: auto
      robust: {type: sat, phi: auto}
      rbf: *auto_rbf
      integrator: semi_implicit
      innovation: current
    controller: *auto_hpftc
  - name: ORACLE.paper                 # the paper's HPFTC (paper_two_link.yaml), as compare_observers.yaml
    observer: {type: oracle}
  - name: FD.paper
    observer: {type: fd, cutoff: 50.0}
  - name: HGO.paper
    observer: {type: hgo, alpha1: 3.0, alpha2: 2.0, eps: 0.002, model_term: false}
  - name: NNO.paper                    # the paper's NNO and HPFTC (the shared ones)

sweep:
  set:
    sensors.profile: [ideal, franka, ati_ft, ur_eseries, hobby_servo]
    sensors.actuator.delay: [0, 1, 2]  # [periods]
  invalid: row                         # the paper's HGO at 2 ms: a failed row with the reason
