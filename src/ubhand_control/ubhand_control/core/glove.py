"""Data-glove set-points: the CyberGlove-style serial framing and a per-user calibration.

Framing implemented (polled binary mode, as CyberGlove's ``G`` command):

* the host sends one byte ``G`` (0x47) to request a record;
* the glove answers ``G``, then ``n_sensors`` data bytes, each 1-255 (0 never appears in
  data), then the terminator 0x00;
* an error reply is ``e``, one error byte, 0x00 (e.g. ``eg``: glove not plugged in).

A record with the wrong header, the wrong number of bytes before its terminator, or any
byte after a terminator that is not a header is a framing error: it is counted and the
parser re-synchronises on the next terminator. Nothing partial is ever returned.

Calibration (YAML, per user)::

    sensors: 18                        # bytes per record
    timeout: 0.1                       # s without a good record -> safe stop
    joints:                            # joint angle [rad] = gain * raw + offset
      - {name: index_proximal, sensor: 5, gain: 0.0123, offset: -0.2, min: 0.0, max: 1.57}

A calibrated angle outside [min, max] is refused for that joint, which keeps its last good
value (never a jump to a bad reading).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ubhand_description.core.validation import ConfigError, Field, load_yaml_file, validate

REQUEST = b"G"
HEADER = 0x47
ERROR_HEADER = 0x65
TERMINATOR = 0x00


class FrameParser:
    """Incremental parser of the glove's byte stream.

    Parameters
    ----------
    n_sensors : int
        Data bytes per record.
    """

    def __init__(self, n_sensors: int):
        self.n_sensors = n_sensors
        self._buffer = bytearray()
        self.framing_errors = 0
        self.glove_errors: list[str] = []

    def feed(self, data: bytes) -> list[np.ndarray]:
        """Take received bytes; return the complete, valid records in them, each an
        array of raw sensor values, shape (n_sensors,)."""
        self._buffer.extend(data)
        records = []
        while True:
            end = self._buffer.find(TERMINATOR)
            if end < 0:
                # Without a terminator, more than one record's worth is already garbage.
                if len(self._buffer) > self.n_sensors + 1:
                    self.framing_errors += 1
                    del self._buffer[:-(self.n_sensors + 1)]
                return records
            frame = bytes(self._buffer[:end])
            del self._buffer[:end + 1]
            if len(frame) == self.n_sensors + 1 and frame[0] == HEADER:
                records.append(np.frombuffer(frame[1:], dtype=np.uint8).astype(float))
            elif len(frame) == 2 and frame[0] == ERROR_HEADER:
                self.glove_errors.append(chr(frame[1]))
            else:
                self.framing_errors += 1


@dataclass(frozen=True)
class JointCalibration:
    name: str
    sensor: int
    gain: float
    offset: float
    min: float
    max: float


@dataclass(frozen=True)
class GloveCalibration:
    """A user's calibration; see the module docstring."""

    sensors: int
    timeout: float
    joints: tuple[JointCalibration, ...]

    @property
    def names(self) -> list[str]:
        return [j.name for j in self.joints]

    def apply(self, raw: np.ndarray, last: np.ndarray) -> tuple[np.ndarray, int]:
        """Joint angles [rad] for one record, the last good angle kept for a joint whose
        value is out of its range. Returns the angles and how many were refused."""
        angles = np.array([j.gain * raw[j.sensor] + j.offset for j in self.joints])
        low = np.array([j.min for j in self.joints])
        high = np.array([j.max for j in self.joints])
        bad = (angles < low) | (angles > high)
        return np.where(bad, last, angles), int(bad.sum())

    def rest(self) -> np.ndarray:
        """Angles before any good record: each joint at the end of its range nearest 0."""
        return np.array([min(max(0.0, j.min), j.max) for j in self.joints])


JOINT_SCHEMA = {
    "name": Field("str", doc="joint name in the set-point"),
    "sensor": Field("int", low=0, doc="byte index in the record"),
    "gain": Field("float", doc="rad per raw unit"),
    "offset": Field("float", doc="rad"),
    "min": Field("float", doc="lowest valid angle [rad]"),
    "max": Field("float", doc="highest valid angle [rad]"),
}
FILE_SCHEMA_KEYS = ("sensors", "timeout", "joints")


def load_calibration(path: str | Path) -> GloveCalibration:
    """Load and validate a glove calibration file.

    Raises
    ------
    ConfigError
        On unknown keys, a sensor index beyond the record, min > max, duplicate joints.
    """
    data = load_yaml_file(path, "glove calibration", "give the path of a calibration YAML "
                                                     "(see config/glove_calibration.yaml)")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected keys {', '.join(FILE_SCHEMA_KEYS)}.")
    top = validate(str(path), {k: v for k, v in data.items() if k != "joints"}, {
        "sensors": Field("int", low=1, high=255, doc="bytes per record"),
        "timeout": Field("float", positive=True, doc="safe stop after this silence [s]")})
    raw_joints = data.get("joints")
    if not isinstance(raw_joints, list) or not raw_joints:
        raise ConfigError(f"{path}: 'joints' must be a non-empty list of joint entries.")
    joints = []
    for i, entry in enumerate(raw_joints):
        values = validate(f"{path} [joints[{i}]]", entry, JOINT_SCHEMA)
        if values["sensor"] >= top["sensors"]:
            raise ConfigError(f"{path} [joints[{i}]]: sensor {values['sensor']} is beyond the "
                              f"{top['sensors']} bytes of a record.")
        if values["min"] > values["max"]:
            raise ConfigError(f"{path} [joints[{i}]]: min > max.")
        joints.append(JointCalibration(**values))
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        raise ConfigError(f"{path}: a joint is named twice in {names}.")
    return GloveCalibration(sensors=top["sensors"], timeout=top["timeout"], joints=tuple(joints))


def load_glove_csv(path: str | Path, n_sensors: int) -> tuple[np.ndarray, np.ndarray]:
    """A recorded glove session: columns ``t`` [s] and ``s0`` .. ``s<n-1>`` (raw bytes).

    Returns times, shape (m,), and raw records, shape (m, n_sensors).
    """
    import csv

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: glove recording not found. Fix: give the CSV's path.")
    with open(path, newline="", encoding="utf-8") as stream:
        reader = csv.DictReader(stream)
        columns = ["t"] + [f"s{i}" for i in range(n_sensors)]
        missing = [c for c in columns if c not in (reader.fieldnames or [])]
        if missing:
            raise ConfigError(f"{path}: missing column(s) {missing}; expected {columns}.")
        rows = []
        for line, row in enumerate(reader, start=2):
            try:
                rows.append([float(row[c]) for c in columns])
            except (TypeError, ValueError):
                raise ConfigError(f"{path}: row {line} has a non-numeric value.") from None
    table = np.array(rows)
    if len(table) == 0 or np.any(np.diff(table[:, 0]) <= 0):
        raise ConfigError(f"{path}: 't' must be strictly increasing and non-empty.")
    return table[:, 0], table[:, 1:]
