"""Recovery of a bag whose recorder was killed (no ROS).

A recorder that dies without finishing leaves its MCAP file without summary, index or
footer (seeking readers, rosbags among them, refuse it) and a ``metadata.yaml`` from its
last refresh. :func:`recover` reads the file front to back up to its last complete record,
writes a complete MCAP file with every message it held (and the run's metadata
records), and ``metadata.yaml`` for it; the original is replaced only once the new file
is complete.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from node_support.core.bag import METADATA, BagInfo, Topic, bag_file


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover` found: messages kept, the last log time [ns], and why the
    read stopped ('' when the file was complete)."""

    messages: int
    end_ns: int | None
    stopped: str


def _qos_profiles(channel: Channel) -> list[dict]:
    text = channel.metadata.get("offered_qos_profiles", "")
    profiles = yaml.safe_load(text) if text else []
    return profiles if isinstance(profiles, list) else []


def recover(folder) -> Recovery:
    """Rewrite bag ``folder`` complete from what its MCAP file holds.

    Raises
    ------
    FileNotFoundError
        When ``folder`` holds no MCAP file.
    """
    folder = Path(folder)
    source = bag_file(folder)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    metadata: list[Metadata] = []
    stopped = ""
    with open(source, "rb") as stream:
        try:
            for record in StreamReader(stream, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
                elif isinstance(record, Metadata):
                    metadata.append(record)
        except (McapError, ValueError, EOFError, OSError) as error:
            stopped = f"{type(error).__name__}: {error}"
    previous = folder / METADATA
    custom = {}
    if previous.is_file():
        info = yaml.safe_load(previous.read_text()) or {}
        custom = info.get("rosbag2_bagfile_information", {}).get("custom_data") or {}
    bag = BagInfo(folder, custom_data=custom)
    partial = source.with_suffix(".mcap.partial")
    with open(partial, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="tendon-robots recorder (recovered)")
        for record in metadata:
            writer.add_metadata(record.name, record.metadata)
        schema_ids = {sid: writer.register_schema(s.name, s.encoding, s.data)
                      for sid, s in schemas.items()}
        channel_ids, topics = {}, {}
        for cid, channel in channels.items():
            channel_ids[cid] = writer.register_channel(
                channel.topic, channel.message_encoding, schema_ids.get(channel.schema_id, 0),
                channel.metadata)
            schema = schemas.get(channel.schema_id)
            topics[cid] = Topic(channel.topic, schema.name if schema else "",
                                _qos_profiles(channel))
        for message in messages:
            if message.channel_id not in channel_ids:
                continue
            writer.add_message(channel_ids[message.channel_id], message.log_time,
                               message.data, message.publish_time, message.sequence)
            topics[message.channel_id].count += 1
            bag.saw(message.log_time)
        writer.finish()
    os.replace(partial, source)
    bag.topics = list(topics.values())
    bag.write()
    return Recovery(sum(t.count for t in bag.topics), bag.end_ns, stopped)
