"""Sim-to-real gap diagnosis (``sim2real``)."""
