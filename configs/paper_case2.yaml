# Case 2 of the paper's Sect. 5.2 (controller comparison, every controller on the NNO):
# NNO + NNAHPFC and NNO + NNBRHFPC against NNO + HPFTC, on the paper's scenario with the
# paper's gains wherever it gives them (the NNO's and HPFTC's are all in Sect. 5.1).
# Run: hpf-pin compare configs/paper_case2.yaml --out runs/case2
#
# NNAHPFC and NNBRHFPC are reconstructions of their classes (BASELINES.md), not
# transcriptions of refs. [17], [18]. Their own parameters are not in the paper; they
# were chosen by short scans on this scenario (10 s runs, RMS force / position error
# over t in [2, 10] s), so that each baseline is well tuned, not set up to lose:
# - both keep HPFTC's K_pp = 25, K_fp = 100, K_d = 200;
# - NNBRHFPC: rho in {10, 25, 50, 100} x K_f in {0, 1}: the error falls as rho grows
#   (rho = 50: 1.98 N, 3.6 mm; rho = 100: 1.33 N, 2.2 mm), but HPFTC's own error falls
#   the same way (HPFTC with rho_c = 100: 1.39 N, 2.3 mm), so rho is kept at HPFTC's
#   rho_c = 50, like K_d, and the comparison is of the methods, not of the switching
#   gain; K_f = 1 was better than 0 at every rho. The paper's RBF and Gamma^-1 = 5.
# - NNAHPFC (10 sigmoid nodes, no sgn term): F_W = G_V in {5, 50, 100, 500, 1000},
#   K_z in {0, 1, 5, 20}, K_f in {0, 1}, kappa in {0, 0.02, 0.1, 1}: rates 5 leave the
#   network too slow (2.5 to 3.0 N); rates 500 and more, or K_z = 20, diverge within
#   10 s; F_W = G_V = 100, K_z = 5 was best; with it, kappa = 0: 0.72 N, 0.91 mm
#   (stable over 20 s too), kappa = 0.02: 0.26 N, 0.30 mm, kappa = 0.1: 1.2 N,
#   kappa = 1: 5.0 N. kappa = 0.02 is used.

extends: paper_two_link.yaml           # the paper's Sect. 5 scenario; below, what differs and the runs
name: paper_case2
description: "Case 2, controller comparison on the NNO: NNO + NNAHPFC, NNO + NNBRHFPC and NNO + HPFTC on the paper's scenario"

plant:
  substeps: 4                          # RK4 steps per 1 ms period (paper_two_link.yaml: 2)

# observer and controller: the shared ones are the paper's NNO and HPFTC (runs may override)

runs:
  - name: NNO+NNAHPFC
    controller:
      type: nnahpfc
      K_pp: 25.0
      K_fp: 100.0
      K_d: 200.0
      K_f: 0.0                         # K_f = 1 within 1 %
      hidden: 10                       # sigmoid nodes
      F_W: 100.0                       # output-layer rate
      G_V: 100.0                       # hidden-layer rate
      kappa: 0.02                      # e-modification [s/rad]
      K_z: 5.0                         # [N m s/rad]
      Z_B: 10.0
      input_scale: 1.0                 # x = [1, q, v^, dq_r, ddq_r]
      v_init: 0.1                      # V^(0) uniform in +-0.1, seeded
      seed: 0
  - name: NNO+NNBRHFPC
    controller:
      type: nnbrhfpc
      K_pp: 25.0
      K_fp: 100.0
      K_d: 200.0
      K_f: 1.0
      gamma: 5.0
      sigma: 0.0
      rho: 50.0                        # [N m] = HPFTC's rho_c (see above)
      robust: {type: sign}
      rbf: {layout: diagonal, nodes: 20, range: [-5, 5], width: 0.5}
  - name: NNO+HPFTC                    # the paper's method: the shared observer and controller
