# Case 1 of the paper's Sect. 5.2 (observer comparison): HGO + IHPFC and HGO + NNBRHFPC
# against NNO + HPFTC, on the paper's scenario (robot, nominal model, wall, friction,
# disturbance, F_d, X_d, 1 kHz) with the paper's gains wherever it gives them.
# Run: hpf-pin compare configs/paper_case1.yaml --out runs/case1
#
# HGO, IHPFC and NNBRHFPC are reconstructions of their classes (BASELINES.md), not
# transcriptions of refs. [24], [19], [18]. Their own parameters are not in the paper;
# they were chosen by short scans on this scenario (RMS force / position error over
# t in [2, 10] s), so that each baseline is well tuned, not set up to lose:
# - every controller keeps HPFTC's K_pp = 25, K_fp = 100, K_d = 200, the paper's RBF
#   (20 nodes on the diagonal of [-5, 5]^4, width 0.5), its Gamma^-1 = 5, and sgn;
# - HGO (scanned with NNBRHFPC, 4 s runs): with the model term, every (alpha1, alpha2,
#   eps) in {(9, 6), (2, 1)} x {0.005, 0.01, 0.03} gave 4.9 to 34 N (the nominal model
#   is far off, and its error enters v^ as a bias); without it, (9, 6, 0.01) 1.29 N,
#   (9, 6, 0.005) 0.56 N, (4, 4, 0.003) 0.51 N, (3, 2, 0.002) 0.48 N: the last is used.
#   q^(0) = q(0) and v(0) = 0, so there is no start-up peaking and no anti-peaking.
# - NNBRHFPC: rho in {10, 25, 50, 100} x K_f in {0, 1}: rho = 50 (= HPFTC's rho_c) was
#   best (0.56 N, 1.25 mm); K_f = 1 and 0 are within 1 %: K_f = 1.
# - IHPFC: gamma_delta in {2, 10, 50, 200, 1000}, with and without delta_max = 50 (=
#   rho_c), K_f in {0, 1}: slow adaptation leaves delta^ small and the error large
#   (gamma_delta = 2: 5.2 N); gamma_delta = 200 with delta_max = 50 was best (0.54 N);
#   without a cap delta^ keeps growing under sgn (gamma_delta = 1000: 9.5 N).

extends: paper_two_link.yaml           # the paper's Sect. 5 scenario; below, what differs and the runs
name: paper_case1
description: "Case 1, observer comparison: HGO + IHPFC, HGO + NNBRHFPC and NNO + HPFTC on the paper's scenario"

plant:
  substeps: 4                          # RK4 steps per 1 ms period (paper_two_link.yaml: 2)

# observer and controller: the shared ones are the paper's NNO and HPFTC (runs may override)

runs:
  - name: HGO+IHPFC
    observer:                          # HGO, reconstruction (ref. [24]'s gains are not in the paper)
      type: hgo
      alpha1: 3.0                      # s^2 + 3 s + 2 = (s + 1)(s + 2)
      alpha2: 2.0
      eps: 0.002                       # [s]; dt alpha1/eps = 1.5 < 2: near the 1 kHz stability limit
      model_term: false                # the nominal model is 50 % off; its term biases v^ (see above)
    controller:
      type: ihpfc
      K_pp: 25.0
      K_fp: 100.0
      K_d: 200.0
      K_f: 1.0                         # J^T (lambda_d + K_f lambda~)
      gamma: 5.0
      kappa: 0.0                       # e-modification off: the paper's RBF barely activates
      delta0: 0.0                      # [N m]
      gamma_delta: 200.0               # [N m / rad]
      delta_max: 50.0                  # [N m] = HPFTC's rho_c
      robust: {type: sign}
      rbf: {layout: diagonal, nodes: 20, range: [-5, 5], width: 0.5}
  - name: HGO+NNBRHFPC
    observer:                          # HGO, reconstruction (ref. [24]'s gains are not in the paper)
      type: hgo
      alpha1: 3.0                      # s^2 + 3 s + 2 = (s + 1)(s + 2)
      alpha2: 2.0
      eps: 0.002                       # [s]; dt alpha1/eps = 1.5 < 2: near the 1 kHz stability limit
      model_term: false                # the nominal model is 50 % off; its term biases v^ (see above)
    controller:
      type: nnbrhfpc
      K_pp: 25.0
      K_fp: 100.0
      K_d: 200.0
      K_f: 1.0
      gamma: 5.0
      sigma: 0.0                       # sigma-modification off (as kappa above)
      rho: 50.0                        # [N m] = HPFTC's rho_c
      robust: {type: sign}
      rbf: {layout: diagonal, nodes: 20, range: [-5, 5], width: 0.5}
  - name: NNO+HPFTC                    # the paper's method: the shared observer and controller
