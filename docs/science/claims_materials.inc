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
     - /work/runs/claims/calib_glass_beads_straight_reversal-x4-3bd7f96cb6b3
     - \15.6
     - 4
     - yes
     - \5.26
     - \0.045
     - \6.88 ± 0.37
     - \3.67 ± 0.14
     - \0.0436 ± 0.0035
     - \0.61 ± 0.34
   * - corundum
     - /work/runs/out/corundum_h15_s30
     - \15.6
     - 4
     - no
     - \3.18
     - \0.067
     - \4.17 ± 0.27
     - \3.09 ± 0.10
     - \0.089 ± 0.017
     - \0.76 ± 0.19
   * - beads
     - /work/runs/out/case_glass_beads_deep24
     - \24.0
     - 8
     - no
     - \2.10
     - \0.055
     - \7.25 ± 0.39
     - \4.51 ± 0.16
     - \0.0586 ± 0.0023
     - \0.393 ± 0.055
