#!/usr/bin/python3
"""Recording ~state with rosbag for a few seconds gives messages without gaps that play back."""
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import rosbag
import rosgraph
import rospy
import rostest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402
from mass_spring_sim.msg import State  # noqa: E402

TOPIC = util.NODE + '/state'


class RosbagTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix='mss_rosbag_')
        self.bag = os.path.join(self.dir, 'state.bag')

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def record(self, seconds):
        self.assertIsNotNone(util.state_listener().wait_next(20.0), 'no ~state')
        p = subprocess.Popen(['rosbag', 'record', '--buffsize=256', '-O', self.bag, TOPIC,
                              '__name:=state_recorder'],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        # Time the recording from when the recorder is subscribed (it starts slowly under load).
        master = rosgraph.Master('/test_rosbag')
        deadline = time.time() + 30.0
        subscribed = False
        while time.time() < deadline and not subscribed:
            _, subs, _ = master.getSystemState()
            subscribed = any(t == TOPIC and '/state_recorder' in nodes for t, nodes in subs)
            time.sleep(0.1)
        self.assertTrue(subscribed, 'rosbag record did not subscribe within 30 s')
        time.sleep(seconds)
        self.assertTrue(util.stop_recorder(p, self.bag),
                        'no bag written (rosbag record exit code %s)' % p.returncode)

    def test_record_without_gaps_and_play_back(self):
        self.record(3.0)
        with rosbag.Bag(self.bag) as bag:
            msgs = [m for _, m, _ in bag.read_messages(topics=[TOPIC])]
        self.assertGreater(len(msgs), 200, 'about 100 Hz for ~3 s expected')
        seqs = [m.header.seq for m in msgs]
        self.assertEqual(seqs, list(range(seqs[0], seqs[0] + len(seqs))), 'gaps in header.seq')
        stamps = [m.header.stamp for m in msgs]
        self.assertTrue(all(a < b for a, b in zip(stamps, stamps[1:])), 'stamps not increasing')
        times = [m.sim_time for m in msgs]
        self.assertTrue(all(a < b for a, b in zip(times, times[1:])), 'sim_time not increasing')
        self.assertTrue(all(len(m.positions) == 400 for m in msgs))
        self.assertTrue(all(util.finite_point(p) for m in msgs[::25] for p in m.positions))

        # Play back onto another topic and receive it.
        received = []
        sub = rospy.Subscriber('/playback/state', State, lambda m: received.append(m.header.seq),
                               queue_size=1000)
        time.sleep(0.5)
        subprocess.run(['rosbag', 'play', '-q', self.bag, TOPIC + ':=/playback/state'],
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=60,
                       check=True)
        time.sleep(1.0)
        sub.unregister()
        self.assertGreater(len(received), 0.9 * len(msgs), 'playback lost messages')
        self.assertTrue(set(received) <= set(seqs))


if __name__ == '__main__':
    rospy.init_node('test_rosbag')
    rostest.rosrun('mass_spring_sim', 'rosbag', RosbagTest)
