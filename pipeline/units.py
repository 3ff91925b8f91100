"""Physical constants shared by every package (SI)."""

GRAVITY_M_S2 = 9.80665
"""Standard gravity (CGPM 1901; ISO 80000-3), m/s²: the one value every weight and load uses."""
