# Observer comparison with one controller: every observer drives the paper's HPFTC
# (paper gains), so differences are the observer's alone. It separates what Case 1
# mixes (there the HGO runs with IHPFC and NNBRHFPC, the NNO with HPFTC).
# Run: hpf-pin compare configs/compare_observers.yaml --out runs/observers
#
# ORACLE: the plant's true velocity (the controller's own error). FD: finite
# difference through a 50 Hz first-order low-pass. HGO: the Case 1 reconstruction
# (alpha1 = 3, alpha2 = 2, eps = 0.002, no model term; see paper_case1.yaml).

extends: paper_two_link.yaml           # the paper's Sect. 5 scenario; below, what differs and the runs
name: compare_observers
description: "Observers compared under one controller (HPFTC, paper gains): oracle, finite difference, HGO, NNO"

plant:
  substeps: 4                          # RK4 steps per 1 ms period (paper_two_link.yaml: 2)

runs:
  - name: ORACLE+HPFTC
    observer: {type: oracle}
  - name: FD+HPFTC
    observer: {type: fd, cutoff: 50.0}  # [Hz]
  - name: HGO+HPFTC
    observer: {type: hgo, alpha1: 3.0, alpha2: 2.0, eps: 0.002, model_term: false}
  - name: NNO+HPFTC                    # the paper's observer: the shared one
