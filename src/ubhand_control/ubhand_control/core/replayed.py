"""The joint control task's controllers as the sim-to-real diagnosis replays them.

A recording of the graph was made by one of :data:`.controllers.KINDS`, configured by the
joint control node's parameters. ``sim2real diagnose`` replays it in closed loop through
that same controller, declared in its ``--params`` file as::

    controller:
      type: object
      object: ubhand_control.core.replayed:JointControl
      parameters:            # the joint_control node's parameters, as in its YAML
        controller: actuator_pid
        actuator_pid: {kp: 120.0, kd: 2.0, compensation: none}
      measured: [alpha, beta]                    # JointControl(...).measured_names
      reference: [alpha_ref, beta_ref, alpha_ref_rate, beta_ref_rate,
                  alpha_ref_effort, beta_ref_effort]
      output: [tau_alpha, tau_beta]

``measured`` are the model's outputs in the kind's ``measured_names`` order (positions:
the diagnosis' models output positions only, so kinds that read ``motor_states``
efforts are refused); ``reference`` the recorded set-point, field after field of the
kind's ``reference_fields`` (e.g. ``/actuator_setpoint.position.alpha``), each over its
``reference_names``; ``output`` the model's inputs in the order of ``actuators``.
"""
from __future__ import annotations

import numpy as np

from ubhand_description.core.validation import ConfigError, validate

from .controllers import build, check_group_names, flat_parameters, parameter_schema


class JointControl:
    """One controller kind of the joint control task behind the replay's
    ``reset()`` / ``update(measured, reference, dt)``.

    Parameters
    ----------
    **parameters
        The joint control node's parameters: the common ones by name, a kind's group
        nested under its name (``actuator_pid: {kp: ...}``) or as ``actuator_pid.kp``.

    Raises
    ------
    ConfigError
        On a parameter the node would refuse, or a kind that reads more of
        ``motor_states`` than positions.
    """

    def __init__(self, **parameters):
        source = "controller.parameters (the joint_control node's)"
        flat = flat_parameters(parameters)
        check_group_names(source, flat)
        values = validate(source, flat, parameter_schema())
        try:
            self.kind = build(values)
        except ValueError as error:
            raise ConfigError(f"{source}: {error}") from None
        if tuple(self.kind.measured_fields) != ("position",):
            raise ConfigError(
                f"{source}: controller {values['controller']} reads the "
                f"{', '.join(self.kind.measured_fields)} of motor_states; a replay gives it "
                f"the model's positions only. Fix: diagnose this run with a kind that "
                f"reads positions, or declare the loop as an object of your own.")
        self.measured_names = list(self.kind.measured_names)
        self.reference_fields = tuple(self.kind.reference_fields)
        self.reference_names = list(self.kind.reference_names)
        self.actuators = list(self.kind.actuators)

    def reset(self) -> None:
        self.kind.reset()

    def update(self, measured: np.ndarray, reference: np.ndarray, dt: float) -> np.ndarray:
        """The command [N m, N or V], shape (n_actuators,), for ``measured`` positions
        (n_measured,) [rad, m] and ``reference`` (n_fields * n_reference,), field-major."""
        n = len(self.reference_names)
        if measured.shape != (len(self.measured_names),) or reference.shape != (
                len(self.reference_fields) * n,):
            raise ValueError(
                f"{type(self.kind).__name__} expects measured {self.measured_names} and "
                f"reference {[f'{f} of {self.reference_names}' for f in self.reference_fields]}"
                f"; got {measured.shape[0]} and {reference.shape[0]} values. Fix the "
                f"controller's measured and reference lists.")
        fields = {field: reference[k * n:(k + 1) * n]
                  for k, field in enumerate(self.reference_fields)}
        return np.asarray(self.kind.update({"position": measured}, self.kind.reference(fields),
                                           dt), dtype=float)
