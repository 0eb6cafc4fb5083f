"""The recorder process closes a complete, readable bag on SIGINT and on SIGTERM."""
import os
import signal
import subprocess
import time

import pytest

os.environ["ROS_DOMAIN_ID"] = "72"
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import rclpy  # noqa: E402
import rclpy.qos  # noqa: E402

from piezo_analysis.bagfile import read_loop_bag  # noqa: E402
from piezo_hysteresis import qos  # noqa: E402
from piezo_hysteresis.messages import chunk_to_msg  # noqa: E402
from piezo_msgs.msg import SampleChunk  # noqa: E402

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
    recorder = subprocess.Popen(
        ["ros2", "run", "piezo_analysis", "recorder", "--ros-args", "-p", f"output:={bag}",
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
                recorder.kill()
                pytest.fail("recorder never subscribed:\n" + recorder.communicate()[0])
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
    for args, message in ((["-p", f"output:={tmp_path / 'bag'}"], "exists already"), ([], "output"),
                          (["-p", f"output:={tmp_path / 'new'}", "-p", "topics:=['a:b/msg/C:sometimes']"], "must be")):
        run = subprocess.run(["ros2", "run", "piezo_analysis", "recorder", "--ros-args", *args],
                             capture_output=True, text=True, timeout=30)
        assert run.returncode == 2 and message in run.stderr
