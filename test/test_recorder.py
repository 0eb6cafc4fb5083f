"""The recorder process closes a complete, readable bag on SIGINT and on SIGTERM."""
import os
import signal
import subprocess
import time

import pytest

os.environ["ROS_DOMAIN_ID"] = "72"
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import rclpy  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from piezo_analysis.bagfile import read_loop_bag  # noqa: E402
from piezo_hysteresis.messages import chunk_to_msg  # noqa: E402
from piezo_msgs.msg import SampleChunk  # noqa: E402

N_MESSAGES = 300


@pytest.fixture(scope="module", autouse=True)
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_every_message_published_before_the_signal_is_in_the_bag(tmp_path, signum):
    bag = tmp_path / "bag"
    recorder = subprocess.Popen(
        ["ros2", "run", "piezo_analysis", "recorder", "--ros-args", "-p", f"output:={bag}",
         "-p", "topics:=['rec_test/desired:piezo_msgs/msg/SampleChunk']"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node = rclpy.create_node("recorder_test_publisher")
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(SampleChunk, "rec_test/desired", qos)
    try:
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1:
            assert time.monotonic() < deadline, "recorder never subscribed"
            time.sleep(0.05)
        for i in range(N_MESSAGES):
            pub.publish(chunk_to_msg(SampleChunk(), "x", 10 * i, [float(i)] * 10, 1e-3))
        recorder.send_signal(signum)          # right after the last publish: nothing waited for
        out, _ = recorder.communicate(timeout=30)
    finally:
        node.destroy_node()
        if recorder.poll() is None:
            recorder.kill()
    assert recorder.returncode == 0, out
    loop = read_loop_bag(bag, "x")
    assert loop.counts["/rec_test/desired"] == N_MESSAGES, out
    assert loop.tracks["/rec_test/desired"].missing.size == 0
    assert (bag / "metadata.yaml").is_file()


def test_refuses_to_overwrite_and_needs_an_output(tmp_path):
    (tmp_path / "bag").mkdir()
    for args, message in ((["-p", f"output:={tmp_path / 'bag'}"], "exists already"), ([], "output")):
        run = subprocess.run(["ros2", "run", "piezo_analysis", "recorder", "--ros-args", *args],
                             capture_output=True, text=True, timeout=30)
        assert run.returncode == 2 and message in run.stderr
