.. list-table:: measured by ``docs/analysis/bulk_zone.py`` (numbers in ``bulk_zone.json``)
   :header-rows: 1

   * - quantity
     - value
   * - DEM run
     - ``calib_glass_rods_straight``, 507 multisphere bodies (4563 spheres), slider moved 60 d; 60 frame pairs after 30 d
   * - bed height H (φ at half its bulk value)
     - 12.61 d
   * - w_top of the quarter-circle fit
     - 2.89 d
   * - w_top in the 3 windows of 10 d
     - 2.95, 2.78, 2.25 d (mean 2.66, std 0.37 d)
   * - spread of w(z) between windows (median over heights of the std)
     - 0.34 d
   * - rms(w/w_top − quarter circle) in each window
     - 0.058, 0.079, 0.057
   * - w at the lowest row
     - 1.03 d at z = 0.25 d
   * - largest w
     - 2.79 d at z = 10.92 d
   * - w at the highest row
     - 2.67 d at z = 12.44 d
   * - zone centre y0, lowest → highest row
     - -0.14 d → +0.62 d
   * - rms(w/w_top − quarter circle), DEM: all rows / z/H ≥ 0.5
     - 0.045 / 0.034
   * - rms(w/w_top − quarter circle), band model H̃ = 13, R = 512
     - 0.053 (w_top = 1.74 a)
