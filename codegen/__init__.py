"""Symbolic EHS model and BLF adaptive NN backstepping controller, generated to C with CasADi."""

__version__ = "0.1.0"
