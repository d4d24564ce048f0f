"""Test-session isolation: every ROS participant of the suite stays on localhost and in
a domain of its own, whatever the user's shell says. Runs before any test imports rclpy."""
from node_support.isolation import TEST_DOMAINS, isolate

SESSION_DOMAIN = isolate(TEST_DOMAINS)
