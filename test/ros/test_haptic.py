#!/usr/bin/python3
"""~reaction_rate 1000 on the 64^2 cloth (haptic.test): ~reaction/cloth/pins comes once per
outer step (1 kHz in real time), each message finite and later than the one before, and
/diagnostics gives the reaction rate and the latency from the end of the step to the messages
handed to roscpp. The latency is a timing figure: logged here, not judged (on this shared
machine its 99th percentile was 0.08 ms alone and 2.7 ms in one run of the whole suite)."""
import math
import os
import sys
import threading
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402

N = util.NODE
WINDOW_S = 5.0


class Stamps(object):
    """Every message's stamp and whether its wrench was finite."""

    def __init__(self, topic):
        self.lock = threading.Lock()
        self.stamps, self.finite = [], True
        self.sub = rospy.Subscriber(topic, WrenchStamped, self._cb, queue_size=1000)

    def _cb(self, msg):
        w = msg.wrench
        ok = all(math.isfinite(v) for v in (w.force.x, w.force.y, w.force.z, w.torque.x,
                                            w.torque.y, w.torque.z))
        with self.lock:
            self.stamps.append(msg.header.stamp.to_sec())
            self.finite = self.finite and ok

    def take(self):
        with self.lock:
            out, self.stamps = self.stamps, []
            return out, self.finite


def simulation_values(msg):
    for s in msg.status:
        if 'simulation' in s.name:
            return {kv.key: kv.value for kv in s.values}
    return None


class HapticTest(unittest.TestCase):
    def test_reactions_at_the_outer_step_rate(self):
        pins = Stamps(N + '/reaction/cloth/pins')
        diag = util.Latest('/diagnostics', DiagnosticArray)
        first = util.Latest(N + '/reaction/cloth/pins', WrenchStamped)
        self.assertIsNotNone(first.wait_next(30.0), 'no ~reaction/cloth/pins')
        time.sleep(2.0)  # the subscription and the node's pacing settle
        pins.take()
        time.sleep(WINDOW_S)
        stamps, finite = pins.take()
        rate = len(stamps) / WINDOW_S
        self.assertTrue(finite, 'a reaction was not finite')
        self.assertGreater(rate, 800.0, 'reactions at %.0f Hz, 1000 asked' % rate)
        self.assertTrue(all(b > a for a, b in zip(stamps, stamps[1:])),
                        'stamps did not increase')
        d = diag.wait_next(5.0, lambda m: simulation_values(m) is not None and
                           'reaction latency p99 [ms]' in simulation_values(m))
        self.assertIsNotNone(d, 'no reaction latency in /diagnostics')
        values = simulation_values(d)
        self.assertGreater(int(values['reaction latency samples']), 500)
        self.assertGreater(float(values['reaction rate [Hz]']), 800.0)
        p50 = float(values['reaction latency p50 [ms]'])
        p99 = float(values['reaction latency p99 [ms]'])
        self.assertTrue(0.0 <= p50 <= p99 < 1e3, values)
        rospy.loginfo('reactions at %.0f Hz, latency p50 %.3f ms, p99 %.3f ms', rate, p50, p99)


if __name__ == '__main__':
    rospy.init_node('test_haptic')
    rostest.rosrun('mass_spring_sim', 'haptic', HapticTest)
