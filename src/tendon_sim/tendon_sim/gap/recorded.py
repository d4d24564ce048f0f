"""The controller a recording of the graph was made with: ``controller: {type: recorded}``.

The recorder stores the run's parameters file in the bag (metadata record ``run``,
:mod:`supervisor.nodes.recorder_node`). Its ``joint_control`` section names the
controller kind and its parameters, which :class:`ubhand_control.core.replayed.JointControl`
builds as the node did. The kind's names are tied to the model's signals through the
model's ``recording`` sources: each measured joint to the output read from
``/motor_states.position.<joint>``, each actuator to the input read from
``/motor_command.effort.<actuator>``; its set-point is read from the recording as
signals named by their source (``/actuator_setpoint.position.alpha``, ...). Parameters
given on a node's command line are not in that file, and so not replayed.
"""
from __future__ import annotations

from pathlib import Path

import yaml

from ubhand_description.core.validation import ConfigError

from .data import DataError

JOINT_CONTROL = "ubhand_control.core.replayed:JointControl"
NODE = "joint_control"


def run_parameters(path: str | Path) -> dict:
    """The ros__parameters of the ``joint_control`` node in the parameters file the
    recording at ``path`` (bag folder or .mcap) was made with.

    Raises
    ------
    DataError
        When the file cannot be read, holds no ``run`` metadata, or its parameters file
        has no ``joint_control`` section.
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    from node_support.core.bag import bag_file

    try:
        with open(bag_file(path), "rb") as stream:
            records = {m.name: m.metadata for m in make_reader(stream).iter_metadata()}
    except (FileNotFoundError, McapError, ValueError, OSError) as error:
        raise DataError(f"{path}: cannot read its metadata ({error}). Fix: give a recording "
                        f"made by the project's recorder.") from None
    text = records.get("run", {}).get("parameters")
    if not text:
        raise DataError(f"{path}: the recording holds no run parameters (metadata 'run'), so "
                        f"the controller that made it is unknown. Fix: record with the "
                        f"recorder's metadata_file set, or declare the controller in "
                        f"--params.")
    try:
        document = yaml.safe_load(text) or {}
        parameters = dict(document[NODE]["ros__parameters"])
    except (yaml.YAMLError, KeyError, TypeError, ValueError):
        raise DataError(f"{path}: the run's parameters file ("
                        f"{records['run'].get('parameters_file', '?')}) has no "
                        f"'{NODE}: ros__parameters:' section: the run had no joint control "
                        f"task to replay. Fix: declare the controller in --params.") from None
    parameters.pop("use_sim_time", None)
    return parameters


def recorded_controller(model, train: str, holdout: str) -> tuple[dict, dict[str, str]]:
    """The ``controller`` mapping (``type: object``, :data:`JOINT_CONTROL`) for the
    recordings ``train`` and ``holdout``, and the sources of the set-point signals it
    reads (name -> ``/topic.field.joint``).

    Raises
    ------
    DataError
        From :func:`run_parameters`.
    ConfigError
        When the two runs were made with different controllers, or the kind's joints or
        actuators are not signals of ``model``.
    """
    from ubhand_control.core.replayed import JointControl

    parameters = run_parameters(train)
    if run_parameters(holdout) != parameters:
        raise ConfigError(f"controller: recorded: {train} and {holdout} were made with "
                          f"different joint_control parameters, so one replay cannot "
                          f"stand for both. Fix: diagnose runs of one controller, or "
                          f"declare the controller in --params.")
    controller = JointControl(**parameters)
    sources = getattr(model, "recording", {})
    signal_of = {source: name for name, source in sources.items()}

    def signals(names, topic, field, kind):
        found = []
        for name in names:
            source = f"/{topic}.{field}.{name}"
            if source not in signal_of:
                raise ConfigError(f"controller: recorded: the recorded controller's {kind} "
                                  f"{name!r} ({source}) is no signal of model {model.name} "
                                  f"(its recording sources: {sorted(sources.values())}).")
            found.append(signal_of[source])
        return found

    measured = signals(controller.measured_names, "motor_states", "position", "joint")
    output = signals(controller.actuators, "motor_command", "effort", "actuator")
    topic = type(controller.kind).reference_topic
    reference = [f"/{topic}.{field}.{name}" for field in controller.reference_fields
                 for name in controller.reference_names]
    mapping = {"type": "object", "object": JOINT_CONTROL, "parameters": parameters,
               "measured": measured, "reference": reference, "output": output}
    return mapping, {name: name for name in reference}
