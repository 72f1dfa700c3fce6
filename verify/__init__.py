"""Verification of the generated C: cffi build, independent reference, closed-loop simulation."""
