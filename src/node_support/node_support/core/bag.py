"""The rosbag2 bag layout the recorder writes and every reader of a run accepts (no ROS).

A bag is a folder (``ros2 bag record -o`` names it) holding ``metadata.yaml`` (rosbag2's
``rosbag2_bagfile_information``, version 9, the layout ``ros2 bag info`` and rosbags
read) and one MCAP file, ``<folder name>_0.mcap`` (profile ``ros2``, ``ros2msg``
schemas, ``cdr`` messages). Times are nanoseconds on the recorder's clock (simulated
time in lockstep).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import yaml

METADATA = "metadata.yaml"
# libyaml's emitter where PyYAML was built with it (its wheels are): the recorder rewrites
# metadata.yaml every chunk, and the pure-Python one took 7.5 ms for a graph's 14 topics
# against 1.8 ms, the same text.
SAFE_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
VERSION = 9
# rmw's "infinite" duration as rosbag2 version 9 writes it.
INFINITE = {"sec": 9223372036, "nsec": 854775807}


def mcap_name(folder: Path) -> str:
    """The MCAP file's name inside bag ``folder``."""
    return f"{Path(folder).name}_0.mcap"


def bag_file(path) -> Path:
    """The MCAP file of a recording given as its bag folder or as the file itself.

    Raises
    ------
    FileNotFoundError
        Naming the path and what was expected there.
    """
    path = Path(path)
    if path.is_file():
        return path
    if path.is_dir():
        listed = path / METADATA
        if listed.is_file():
            info = yaml.safe_load(listed.read_text()).get("rosbag2_bagfile_information", {})
            for relative in info.get("relative_file_paths", []):
                candidate = path / Path(relative).name
                if candidate.is_file():
                    return candidate
        found = sorted(path.glob("*.mcap"))
        if len(found) == 1:
            return found[0]
        raise FileNotFoundError(f"{path}: a bag folder holds one .mcap file and its "
                                f"{METADATA}; found {len(found)} .mcap files")
    raise FileNotFoundError(f"{path}: no such bag folder or .mcap file")


def qos_profile(history: str, depth: int, reliability: str, durability: str) -> dict:
    """One offered QoS profile as rosbag2 version 9 writes it (lower-case policy names;
    the durations rmw's infinite, which is what a publisher that sets none offers)."""
    return {"history": history, "depth": int(depth), "reliability": reliability,
            "durability": durability, "deadline": dict(INFINITE), "lifespan": dict(INFINITE),
            "liveliness": "automatic", "liveliness_lease_duration": dict(INFINITE),
            "avoid_ros_namespace_conventions": False}


def qos_yaml(profiles: list[dict]) -> str:
    """``offered_qos_profiles`` as the YAML text rosbag2 stores (in the MCAP channel's
    metadata and in ``metadata.yaml``)."""
    return yaml.safe_dump(profiles, sort_keys=False, default_flow_style=False)


@dataclass
class Topic:
    """A recorded topic: name, ``pkg/msg/Type``, its offered QoS profiles (each as
    :func:`qos_profile` makes it), and how many messages were written."""

    name: str
    type: str
    offered_qos_profiles: list[dict]
    count: int = 0


@dataclass
class BagInfo:
    """What ``metadata.yaml`` says of a bag."""

    folder: Path
    topics: list[Topic] = field(default_factory=list)
    start_ns: int | None = None
    end_ns: int | None = None
    custom_data: dict = field(default_factory=dict)

    def saw(self, stamp_ns: int) -> None:
        """A message logged at ``stamp_ns``."""
        self.start_ns = stamp_ns if self.start_ns is None else min(self.start_ns, stamp_ns)
        self.end_ns = stamp_ns if self.end_ns is None else max(self.end_ns, stamp_ns)

    def as_dict(self) -> dict:
        count = sum(t.count for t in self.topics)
        start = self.start_ns or 0
        duration = (self.end_ns - start) if self.end_ns is not None else 0
        name = mcap_name(self.folder)
        return {"rosbag2_bagfile_information": {
            "version": VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.type,
                                    "serialization_format": "cdr",
                                    "offered_qos_profiles": t.offered_qos_profiles,
                                    "type_description_hash": ""},
                 "message_count": t.count} for t in self.topics],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [name],
            "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": dict(self.custom_data),
            "ros_distro": "jazzy",
        }}

    def write(self) -> None:
        """Write ``metadata.yaml``, replacing the old one in one step (a reader never sees
        half a file)."""
        target = Path(self.folder) / METADATA
        partial = target.with_suffix(".yaml.partial")
        partial.write_text(yaml.dump(self.as_dict(), Dumper=SAFE_DUMPER, sort_keys=False))
        os.replace(partial, target)
