"""A node process asked to stop ends, even when a node's teardown never returns
(rclpy's last teardown call has hung so in a graph stopped all at once)."""
import subprocess
import sys

# In a child, on the session's domain (the environment conftest set): a node that
# says it has finished, so run_nodes stops by itself, and whose teardown hangs.
CHILD = """
import time
from rclpy.node import Node
from node_support import loop
loop.TEARDOWN_LIMIT = 1.0

class HangsInTeardown(Node):
    def __init__(self):
        super().__init__("hangs_in_teardown")
        self.finished = True

    def destroy_node(self):
        time.sleep(3600.0)

loop.run_nodes(lambda: [HangsInTeardown()], [])
"""


def test_a_teardown_that_hangs_ends_the_process_with_every_threads_stack():
    result = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 1, result.stderr[-2000:]
    assert "Timeout (0:00:01)!" in result.stderr, result.stderr[-2000:]
    assert "in destroy_node" in result.stderr, result.stderr[-2000:]
