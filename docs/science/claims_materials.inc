.. list-table::
   :header-rows: 1

   * - material
     - ensemble
     - H/d
     - N
     - γ max
     - γ of w0
     - w0 [d]
     - w_s [d]
     - γ_on
     - γ_end
   * - beads
     - /tmp/demo_out/dem/demo_glass_beads_straight
     - 15.6
     - 4
     - 2.55
     - 0.045
     - 6.88 ± 0.37
     - 3.67 ± 0.15
     - 0.0441 ± 0.0051
     - 0.622 ± 0.11
   * - corundum
     - /work/runs/out/corundum_h15_s30
     - 15.6
     - 3
     - 3.17
     - 0.062
     - 4.68 ± 1.2
     - 3.17 ± 0.084
     - 0.0693 ± 0.021
     - 0.659 ± 0.15
   * - beads
     - /work/runs/out/case_glass_beads_deep24
     - 24.0
     - 8
     - 2.10
     - 0.055
     - 7.25 ± 0.39
     - 4.51 ± 0.16
     - 0.0586 ± 0.0023
     - 0.393 ± 0.055
