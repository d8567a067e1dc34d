"""The stiffness as the dynamics sees it: Fourier series, lookup tables, and the fit of a curve."""
