# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The recorder process closes a complete, readable bag on SIGINT and on SIGTERM."""
import signal
import subprocess
import time

import pytest


import rclpy  # noqa: E402
import rclpy.qos  # noqa: E402

from piezo_bringup import node_process  # noqa: E402
from piezo_recordings.bag import read_loop_bag  # noqa: E402
from piezo_msgs.msg import SampleChunk  # noqa: E402
from piezo_ros import qos  # noqa: E402
from piezo_ros.messages import chunk_to_msg  # noqa: E402

N_MESSAGES = 300


@pytest.fixture(scope="module", autouse=True)
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.mark.parametrize("signum, durability", [(signal.SIGINT, ""), (signal.SIGTERM, ""),
                                                (signal.SIGTERM, ":volatile")])
def test_every_message_published_before_the_signal_is_in_the_bag(tmp_path, signum, durability):
    bag = tmp_path / "bag"
    recorder = node_process.start(
        "piezo_recorder", "recorder", ["--ros-args", "-p", f"output:={bag}",
                                       "-p", f"topics:=['rec_test/desired:piezo_msgs/msg/SampleChunk{durability}']"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node = rclpy.create_node("recorder_test_publisher")
    # The loop's own QoS (transient_local), or a plain volatile publisher recorded as such.
    profile = qos.stream() if not durability else rclpy.qos.QoSProfile(depth=1000)
    pub = node.create_publisher(SampleChunk, "rec_test/desired", profile)
    try:
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1:
            if time.monotonic() > deadline:
                node_process.signal_group(recorder, signal.SIGKILL)
                pytest.fail("recorder never subscribed:\n" + recorder.communicate()[0])
            time.sleep(0.05)
        for i in range(N_MESSAGES):
            pub.publish(chunk_to_msg(SampleChunk(), "x", 10 * i, [float(i)] * 10, 1e-3))
        node_process.signal_group(recorder, signum)    # right after the last publish: nothing waited for
        out, _ = recorder.communicate(timeout=30)
    finally:
        node.destroy_node()
        if recorder.poll() is None:
            node_process.signal_group(recorder, signal.SIGKILL)
    assert recorder.returncode == 0, out
    loop = read_loop_bag(bag, "x")
    assert loop.counts.get("/rec_test/desired", 0) == N_MESSAGES, out
    assert loop.tracks["/rec_test/desired"].missing.size == 0
    assert (bag / "metadata.yaml").is_file()


def test_refuses_to_overwrite_and_needs_an_output(tmp_path):
    (tmp_path / "bag").mkdir()
    for args, message in ((["-p", f"output:={tmp_path / 'bag'}"], "exists already"), ([], "output"),
                          (["-p", f"output:={tmp_path / 'new'}", "-p", "topics:=['a:b/msg/C:sometimes']"], "must be")):
        run = subprocess.run(["ros2", "run", "piezo_recorder", "recorder", "--ros-args", *args],
                             capture_output=True, text=True, timeout=30)
        assert run.returncode == 2 and message in run.stderr


def test_after_sigkill_the_closed_parts_of_a_split_recording_are_readable(tmp_path):
    """SIGKILL cannot be caught: with split_seconds the parts closed before it are complete bags."""
    bag = tmp_path / "bag"
    recorder = node_process.start(
        "piezo_recorder", "recorder", ["--ros-args", "-p", f"output:={bag}", "-p", "split_seconds:=1.0",
                                       "-p", "topics:=['rec_kill/desired:piezo_msgs/msg/SampleChunk']"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node = rclpy.create_node("recorder_kill_publisher")
    pub = node.create_publisher(SampleChunk, "rec_kill/desired", qos.stream())
    published = []
    try:
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1:
            assert time.monotonic() < deadline, "recorder never subscribed"
            time.sleep(0.05)
        t0 = time.monotonic()
        i = 0
        while time.monotonic() - t0 < 3.5:            # three closed parts and one open
            pub.publish(chunk_to_msg(SampleChunk(), "x", 10 * i, [float(i)] * 10, 1e-3))
            published.append(i)
            i += 1
            time.sleep(0.01)
        node_process.signal_group(recorder, signal.SIGKILL)
        recorder.communicate(timeout=30)
    finally:
        node.destroy_node()
        if recorder.poll() is None:
            node_process.signal_group(recorder, signal.SIGKILL)
    parts = sorted(bag.glob("part_*"))
    closed = [p for p in parts if (p / "metadata.yaml").is_file()]
    assert len(closed) >= 2 and len(parts) == len(closed) + 1, parts    # the open part is the loss
    loop = read_loop_bag(bag, "x")
    n = loop.counts["/rec_kill/desired"]
    # Every message of the closed parts is there, in order from the first, none twice.
    track = loop.tracks["/rec_kill/desired"]
    assert n >= 100 and track.missing.size == 0 and loop.duplicates["/rec_kill/desired"] == 0
    assert n < len(published)
