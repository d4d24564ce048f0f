"""What every node of the graph shares, so that the conventions of DESIGN.md (QoS per
stream kind, parameters validated at start-up, bad messages rejected and counted, one
way to run a node) are written once. No module here holds a device's or a controller's
logic."""
from ubhand_description.core.validation import ConfigError, Field

from .loop import DeadlineTask, next_deadline, run_deadline_loop, run_node
from .messages import (PartialState, joint_state, read_joint_state, read_partial_joint_state,
                       stamp_from_seconds, stamp_seconds)
from .parameters import ROS_PARAMETERS, declare_validated, is_lockstep, node_options
from .qos import LOCKSTEP_WRITER_DEPTH, latched_qos, setpoint_qos, stream_qos
from .status import StatusReporter

__all__ = ["ConfigError", "DeadlineTask", "Field", "LOCKSTEP_WRITER_DEPTH", "PartialState",
           "ROS_PARAMETERS", "StatusReporter", "declare_validated", "is_lockstep",
           "joint_state", "latched_qos", "next_deadline", "node_options", "read_joint_state",
           "read_partial_joint_state", "run_deadline_loop", "run_node", "setpoint_qos",
           "stamp_from_seconds", "stamp_seconds", "stream_qos"]
