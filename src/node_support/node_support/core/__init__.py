"""The node plumbing's pure parts (no ROS): loop timing, verdict frames, the bag layout,
the shared-memory ring and the JointState wire form the chain hands its relay."""
