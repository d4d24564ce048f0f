"""The harness keeps DDS discovery on localhost, in a domain of the test session's own."""
import os

from node_support.isolation import DEMO_DOMAINS, TEST_DOMAINS, isolate


def test_harness_sets_localhost_discovery_and_its_own_domain():
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    domain = int(os.environ["ROS_DOMAIN_ID"])
    assert domain in TEST_DOMAINS and domain not in DEMO_DOMAINS
    assert "ROS_LOCALHOST_ONLY" not in os.environ


def test_isolate_overrides_whatever_the_shell_set(monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    monkeypatch.setenv("ROS_DOMAIN_ID", "0")
    domain = isolate(DEMO_DOMAINS, seed=7)
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert os.environ["ROS_DOMAIN_ID"] == str(domain) == "8"


def test_a_node_sees_the_isolated_domain():
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        assert context.get_domain_id() == int(os.environ["ROS_DOMAIN_ID"])
    finally:
        rclpy.shutdown(context=context)


def test_a_demo_keeps_the_users_domain_but_never_their_discovery_range(monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    monkeypatch.setenv("ROS_DOMAIN_ID", "42")
    assert isolate(DEMO_DOMAINS, seed=7, keep_user_domain=True) == 42
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    monkeypatch.delenv("ROS_DOMAIN_ID")
    assert isolate(DEMO_DOMAINS, seed=7, keep_user_domain=True) == 8
