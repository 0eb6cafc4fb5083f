# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""rosbag2 (mcap) files through the `rosbags` library: type registration, reading the loop's topics back.

ROS-free: the project's message types are registered from their ``.msg`` text (the bags the
recorder writes carry it too), so a bag is read without a ROS installation.
"""
from __future__ import annotations

import os
import pathlib
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

CUSTOM_PACKAGES = ("piezo_msgs",)


def _msg_dirs(package: str):
    """``share/<package>/msg`` under every prefix of ``AMENT_PREFIX_PATH`` (where an installed ROS
    package's files are: what ament_index looks up, without needing it), then the source tree.
    """
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            yield pathlib.Path(prefix) / "share" / package / "msg"
    yield pathlib.Path(__file__).resolve().parents[2] / package / "msg"


def typestore():
    """A ROS 2 Jazzy typestore with the project's message types registered from their .msg text."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for package in CUSTOM_PACKAGES:
        for directory in _msg_dirs(package):
            if directory.is_dir():
                for path in sorted(directory.glob("*.msg")):
                    types.update(get_types_from_msg(path.read_text(), f"{package}/msg/{path.stem}"))
                break
        else:
            raise FileNotFoundError(f"no .msg files found for {package}")
    store.register(types)
    return store


@dataclass
class SignalTrack:
    """A SampleChunk topic re-assembled by sample index."""

    values: np.ndarray
    present: np.ndarray           # bool per index
    stamps_ns: dict = field(default_factory=dict)   # first_sample_index -> receive time
    final_seen: bool = False
    sample_time: float = float("nan")   # [s], from the messages

    @property
    def missing(self) -> np.ndarray:
        return np.flatnonzero(~self.present)


@dataclass
class LoopBag:
    """What one tracking run left in its bag."""

    tracks: dict           # topic -> SignalTrack
    weights: list          # deserialised Weights messages in order
    databases: list        # (database_index, first_sample_index, n) in order
    counts: dict           # topic -> message count
    duplicates: dict       # topic -> number of sample indices received twice


def bag_paths(path) -> list[pathlib.Path]:
    """The readable bags of a recording: the bag itself, or the closed parts of a split one.

    A part without metadata.yaml was still open when the recorder died (SIGKILL) and is
    skipped. Raises FileNotFoundError when nothing is readable.
    """
    path = pathlib.Path(path)
    if (path / "metadata.yaml").is_file() or path.suffix in (".mcap", ".db3"):
        return [path]
    parts = sorted(p for p in path.glob("part_*") if (p / "metadata.yaml").is_file())
    if not parts:
        raise FileNotFoundError(f"{path}: no closed rosbag2 bag (metadata.yaml) in it")
    return parts


def read_loop_bag(path, axis: str = "x") -> LoopBag:
    """Read the SampleChunk, Database and Weights topics of ``axis`` from a bag the project wrote."""
    from rosbags.highlevel import AnyReader

    store = typestore()
    chunks = defaultdict(list)
    weights, databases, counts = [], [], defaultdict(int)
    sample_times = {}
    with AnyReader(bag_paths(path), default_typestore=store) as reader:
        for connection, timestamp, raw in reader.messages():
            counts[connection.topic] += 1
            if connection.msgtype == "piezo_msgs/msg/SampleChunk":
                msg = reader.deserialize(raw, connection.msgtype)
                if msg.axis == axis:
                    chunks[connection.topic].append((int(msg.first_sample_index), np.asarray(msg.values),
                                                     bool(msg.final), timestamp))
                    sample_times[connection.topic] = float(msg.sample_time)
            elif connection.msgtype == "piezo_msgs/msg/Weights":
                msg = reader.deserialize(raw, connection.msgtype)
                if msg.axis == axis:
                    weights.append(msg)
            elif connection.msgtype == "piezo_msgs/msg/Database":
                msg = reader.deserialize(raw, connection.msgtype)
                if msg.axis == axis:
                    databases.append((int(msg.database_index), int(msg.first_sample_index), len(msg.x)))
    tracks, duplicates = {}, {}
    for topic, items in chunks.items():
        n = max(first + v.shape[0] for first, v, _, _ in items)
        values, present = np.full(n, np.nan), np.zeros(n, dtype=bool)
        dup = 0
        track = SignalTrack(values, present, sample_time=sample_times.get(topic, float("nan")))
        for first, v, final, stamp in items:
            dup += int(present[first:first + v.shape[0]].sum())
            values[first:first + v.shape[0]] = v
            present[first:first + v.shape[0]] = True
            track.stamps_ns[first] = stamp
            track.final_seen |= final
        tracks[topic] = track
        duplicates[topic] = dup
    return LoopBag(tracks, weights, databases, dict(counts), duplicates)
