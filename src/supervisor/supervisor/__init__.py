"""Supervisor watchdog, MCAP recorder and the conventions every node of the graph shares."""
