"""Bring-up of the graph: in-process lockstep runner, demos, scenarios."""
