.. list-table::
   :header-rows: 1

   * - material
     - ensemble
     - H/d
     - N
     - reversed
     - γ max
     - γ of w0
     - w0 [d]
     - w_s [d]
     - γ_on
     - γ_end
   * - beads
     - /work/runs/claims_runs/calib_glass_beads_straight_reversal-x4-3bd7f96cb6b3
     - \15.6
     - 4
     - yes
     - \5.38
     - \0.045
     - \6.88 ± 0.37
     - \3.60 ± 0.16
     - \0.0441 ± 0.0029
     - \0.626 ± 0.020
   * - corundum
     - /work/runs/claims_runs/calib_corundum_straight_reversal-x4-1c422d74c374
     - \15.6
     - 4
     - yes
     - \6.68
     - \0.068
     - \4.17 ± 0.27
     - \2.982 ± 0.076
     - \0.093 ± 0.020
     - \1.0 ± 1.6
   * - rods
     - /work/runs/claims_runs/calib_glass_rods_straight_reversal-x4-9e8302e4d1ee
     - \14.7
     - 4
     - yes
     - \6.22
     - \0.099
     - \6.01 ± 0.34
     - \3.14 ± 0.21
     - \0.104 ± 0.015
     - \4.0 ± 1.3
   * - beads
     - /work/runs/out/case_glass_beads_deep24
     - \24.0
     - 4
     - no
     - \2.11
     - \0.053
     - \6.86 ± 0.56
     - \4.34 ± 0.26
     - \0.0588 ± 0.0044
     - \0.380 ± 0.062
