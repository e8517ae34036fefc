.. list-table::
   :header-rows: 1

   * - claim
     - paper
     - quantity
     - rule
     - ours
     - N
     - verdict
     - figure
     - note
   * - \(1) the decrease of w is more pronounced for irregular grains
     - (w0/w_s) corundum / beads ≈ 1.1 at H/d = 15.6 (1.4 sand / glass at H/d = 68)
     - (w0/w_s)_corundum / (w0/w_s)_beads
     - > 1
     - \0.733 ± 0.073
     - 4
     - not reproduced
     - decrease.png
     - jackknife per ensemble, propagated
   * - \(2a) w starts decreasing at γ ≈ 0.1 (irregular grains)
     - γ_on ≈ 0.1
     - γ_on corundum
     - within a factor 2 of 0.1
     - \0.093 ± 0.020
     - 4
     - reproduced
     - decrease.png
     - jackknife over realizations
   * - \(2b) ... and stops around γ ≈ 1 (irregular grains)
     - γ_end ≈ 1
     - γ_end corundum
     - within a factor 2 of 1
     - \1.0 ± 1.6
     - 4
     - not resolved
     - decrease.png
     - jackknife over realizations
   * - \(2c) these strains are about 2× smaller for spherical beads
     - γ_on corundum / beads ≈ 2
     - γ_on corundum / γ_on beads
     - within a factor 1.5 of 2
     - \2.11 ± 0.47
     - 4
     - not resolved
     - decrease.png
     - jackknife per ensemble, propagated
   * - \(2d) (the end strain)
     - γ_end corundum / beads ≈ 2
     - γ_end corundum / γ_end beads
     - within a factor 1.5 of 2
     - \1.7 ± 2.6
     - 4
     - not resolved
     - decrease.png
     - jackknife per ensemble, propagated
   * - \(3) w_s (in d) is about 30 % larger for beads than for irregular grains
     - w_s beads / corundum ≈ 1.3
     - w_s beads / w_s corundum
     - \1.3 ± 0.15
     - \1.208 ± 0.062
     - 4
     - not resolved
     - decrease.png
     - jackknife per ensemble, propagated
   * - \(4a) the rapid decrease is followed by a slight increase (beads)
     - dw/dγ > 0 after the decrease
     - dw/dγ (γ > γ_end) beads
     - > 0
     - -0.059 ± 0.033 d
     - 4
     - not resolved
     - decrease.png
     - jackknife over realizations
   * - \(4b) (corundum)
     - dw/dγ > 0 after the decrease
     - dw/dγ (γ > γ_end) corundum
     - > 0
     - -0.069 ± 0.040 d
     - 4
     - not resolved
     - decrease.png
     - jackknife over realizations
   * - \(5) rods: w slightly increases before it decreases
     - mean w before γ_on − w0 > 0
     - early rise rods
     - > 0
     - —
     - 4
     - not resolved
     - decrease.png
     - jackknife over realizations
   * - \(6a) rods: the strain of the decrease is 3–6× larger (than corundum)
     - γ_end rods / corundum in 3–6
     - γ_end rods / γ_end corundum
     - in [3, 6]
     - \3.8 ± 6.2
     - 4
     - not resolved
     - decrease.png
     - jackknife per ensemble, propagated
   * - \(6b) (than silica gel beads)
     - γ_end rods / beads in 3–6
     - γ_end rods / γ_end beads
     - in [3, 6]
     - \6.4 ± 2.1
     - 4
     - not resolved
     - decrease.png
     - jackknife per ensemble, propagated
   * - \(6c) rods: the late increase is significant
     - dw/dγ > 0 after the decrease
     - dw/dγ (γ > γ_end) rods
     - > 0
     - \0.21 ± 0.33 d
     - 4
     - not resolved
     - decrease.png
     - jackknife over realizations
   * - \(7) rods: w_s lies between the beads' and the irregular grains'
     - w_s corundum < w_s rods < w_s beads
     - (w_s rods − w_s cor) / (w_s beads − w_s cor)
     - in (0, 1)
     - \0.25 ± 0.36
     - 4
     - not resolved
     - decrease.png
     - jackknife per ensemble, propagated
   * - \(8a) rods order under shear (S grows)
     - S increases with shear
     - S(late) − S(start) rods
     - > 0
     - \0.174 ± 0.039
     - 4
     - reproduced
     - rods/forward/order_vs_gamma.png
     - mean over realizations, jackknife
   * - \(8b) rods align (Θ_av falls towards the streamlines)
     - Θ_av decreases
     - Θ_av(start) − Θ_av(late) rods
     - > 0
     - \0.6 ± 3.8 deg
     - 4
     - not resolved
     - rods/forward/order_vs_gamma.png
     - mean over realizations, jackknife
   * - \(9a) reversal: w jumps above the random start's w0 (beads)
     - w0(reversed) − w0(random) > 0
     - jump beads
     - > 0
     - -1.6 ± 1.1 d
     - 4
     - not resolved
     - reversal.png
     - jackknife over realizations
   * - \(9b) reversal: w jumps above the random start's w0 (corundum)
     - w0(reversed) − w0(random) > 0
     - jump corundum
     - > 0
     - \1.56 ± 0.16 d
     - 4
     - reproduced
     - reversal.png
     - jackknife over realizations
   * - \(9c) reversal: w jumps above the random start's w0 (rods)
     - w0(reversed) − w0(random) > 0
     - jump rods
     - > 0
     - -1.9 ± 1.1 d
     - 4
     - not resolved
     - reversal.png
     - jackknife over realizations
   * - \(10a) reversal: w stops decreasing until γ ≈ 0.5, then shrinks (beads)
     - slope on 0.1–0.5 above the slope on 0.5–1.5
     - dw/dγ[0.1, 0.5] − dw/dγ[0.5, 1.5] beads
     - > 0
     - -3.2 ± 2.6 d
     - 4
     - not resolved
     - reversal.png
     - jackknife over realizations
   * - \(10b) reversal: w stops decreasing until γ ≈ 0.5, then shrinks (corundum)
     - slope on 0.1–0.5 above the slope on 0.5–1.5
     - dw/dγ[0.1, 0.5] − dw/dγ[0.5, 1.5] corundum
     - > 0
     - -5.0 ± 5.1 d
     - 4
     - not resolved
     - reversal.png
     - jackknife over realizations
   * - \(10c) reversal: w stops decreasing until γ ≈ 0.5, then shrinks (rods)
     - slope on 0.1–0.5 above the slope on 0.5–1.5
     - dw/dγ[0.1, 0.5] − dw/dγ[0.5, 1.5] rods
     - > 0
     - -1.2 ± 2.7 d
     - 4
     - not resolved
     - reversal.png
     - jackknife over realizations
   * - \(10d) reversal: rods' w even increases on the plateau
     - dw/dγ[0.1, 0.5] > 0
     - dw/dγ[0.1, 0.5] rods
     - > 0
     - -1.9 ± 2.5 d
     - 4
     - not resolved
     - reversal.png
     - jackknife over realizations
