#!/usr/bin/python3
"""Recording ~state with rosbag for ~duration seconds (rosbag.test: 30; scripts/rosbag_soak.sh:
300 by default) gives every message the node published, without a gap in header.seq, at its
~state rate, and the bag plays back. Prints the figures for docs/reliability.md."""
import os
import shutil
import struct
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
        duration = float(rospy.get_param('~duration', 3.0))
        rate_hz = float(rospy.get_param('/mass_spring_node/state_rate'))  # set in rosbag.test
        self.record(duration)
        # The serialized message starts with its std_msgs/Header: seq (uint32), then the stamp
        # (uint32 secs, uint32 nsecs). Both are read raw from every message, so that a 5-minute
        # bag (30 000 states) need not be deserialized; every 10th is deserialized in full.
        seqs, stamps, sample = [], [], []
        with rosbag.Bag(self.bag) as bag:
            for k, (_, raw, _) in enumerate(bag.read_messages(topics=[TOPIC], raw=True)):
                seq, secs, nsecs = struct.unpack_from('<III', raw[1])
                seqs.append(seq)
                stamps.append(secs * 1000000000 + nsecs)
                if k % 10 == 0:
                    msg = State()
                    msg.deserialize(raw[1])
                    sample.append(msg)
        gaps = sum(1 for a, b in zip(seqs, seqs[1:]) if b != a + 1)
        size_mb = os.path.getsize(self.bag) / 1e6
        print('[rosbag] %d states recorded in %.0f s (%.1f Hz), seq %d..%d, %d gaps, bag %.1f MB'
              % (len(seqs), duration, len(seqs) / duration, seqs[0], seqs[-1], gaps, size_mb))
        sys.stdout.flush()
        self.assertEqual(gaps, 0, 'gaps in header.seq')
        self.assertEqual(seqs, list(range(seqs[0], seqs[0] + len(seqs))), 'gaps in header.seq')
        # The node kept its rate the whole time (a gap-free bag of a stalled node would pass).
        self.assertGreater(len(seqs), 0.9 * rate_hz * duration,
                           'about %.0f Hz for %.0f s expected' % (rate_hz, duration))
        self.assertTrue(all(a < b for a, b in zip(stamps, stamps[1:])), 'stamps not increasing')
        self.assertEqual([m.header.stamp.to_nsec() for m in sample], stamps[::10],
                         'raw header read wrongly')
        times = [m.sim_time for m in sample]
        self.assertTrue(all(a < b for a, b in zip(times, times[1:])), 'sim_time not increasing')
        self.assertTrue(all(len(m.positions) == 400 for m in sample))
        self.assertTrue(all(util.finite_point(p) for m in sample for p in m.positions))

        # Play back onto another topic and receive it.
        received = []
        sub = rospy.Subscriber('/playback/state', State, lambda m: received.append(m.header.seq),
                               queue_size=1000)
        time.sleep(0.5)
        # The first 3 s of the bag (a 5-minute bag would take 5 minutes to play).
        subprocess.run(['rosbag', 'play', '-q', '-u', '3', self.bag,
                        TOPIC + ':=/playback/state'],
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=60,
                       check=True)
        time.sleep(1.0)
        sub.unregister()
        in_first_3s = sum(1 for q in seqs if q - seqs[0] < 3.0 * rate_hz)
        self.assertGreater(len(received), 0.9 * in_first_3s,
                           'playback lost messages')
        self.assertTrue(set(received) <= set(seqs))


if __name__ == '__main__':
    rospy.init_node('test_rosbag')
    rostest.rosrun('mass_spring_sim', 'rosbag', RosbagTest)
