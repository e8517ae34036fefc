"""The fluctuating band model of split-bottom shear (numpy/numba only)."""
