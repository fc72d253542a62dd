#!/usr/bin/python3
"""A scene stepped at 3x its critical step: the node detects the blow-up, recovers with smaller
steps, reports it on ~events and /diagnostics, and keeps publishing finite state."""
import math
import os
import sys
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from std_srvs.srv import SetBool

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402

N = util.NODE
SCENE_TIME_STEP_S = 0.03  # test/ros/scenes/unstable_rope.yaml


class RecoveryTest(unittest.TestCase):
    def test_recovers_and_keeps_running(self):
        util.wait_for_service(N + '/pause')
        events = util.EventListener()
        diag = util.Latest('/diagnostics', DiagnosticArray)
        state = util.state_listener()
        self.assertIsNotNone(state.wait_next(20.0), 'no ~state')
        # Started paused: subscribe first, then run into the instability.
        deadline = time.time() + 10.0
        while events.sub.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.05)
        self.assertTrue(rospy.ServiceProxy(N + '/pause', SetBool)(False).success)

        event = events.wait_for(lambda e: e.what == 'instability', 30.0)
        self.assertIsNotNone(event, 'no instability event')
        self.assertIn('recovered', event.detail)
        self.assertIn('time step', event.detail)

        # The node keeps running: fresh, finite states with the step advancing.
        first = state.wait_next(5.0)
        self.assertIsNotNone(first)
        time.sleep(1.0)
        later = state.wait_next(5.0)
        self.assertIsNotNone(later)
        self.assertGreater(later.step, first.step)
        for msg in (first, later):
            self.assertTrue(all(util.finite_point(p) for p in msg.positions))
            self.assertTrue(all(util.finite_point(v) for v in msg.velocities))
            self.assertGreaterEqual(msg.instability_events, 1)
            self.assertTrue(math.isfinite(msg.kinetic_energy))
            # The scene's step was about 3x critical; the recovered one is below it.
            self.assertGreater(SCENE_TIME_STEP_S / msg.critical_time_step, 2.5)
            self.assertLess(msg.time_step, msg.critical_time_step)

        # Counted in /diagnostics.
        def has_recovery(array):
            for status in array.status:
                values = {kv.key: kv.value for kv in status.values}
                if 'recoveries' in values and int(values['recoveries']) >= 1:
                    return True
            return False
        self.assertIsNotNone(diag.wait_next(10.0, has_recovery), 'no recovery in /diagnostics')


if __name__ == '__main__':
    rospy.init_node('test_recovery')
    rostest.rosrun('mass_spring_sim', 'recovery', RecoveryTest)
