#!/usr/bin/python3
"""Interaction as rviz does it: InteractiveMarkerFeedback on ~interaction/feedback drags the
nearest node, the right-click menu pins, unpins, cuts and releases, pin handles move pins.
Runs with the simulated /clock (publish_clock), which must start above 1 s."""
import os
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Point
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import InteractiveMarkerFeedback as Feedback
from visualization_msgs.msg import InteractiveMarkerInit, InteractiveMarkerUpdate

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402

N = util.NODE
PIN_HERE, UNPIN, CUT_HERE, RELEASE = 1, 2, 3, 4  # menu entry ids, in insertion order

pose_at = util.pose_at


class InteractionTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        for s in ('reset', 'pause'):
            util.wait_for_service(N + '/' + s)
        cls.reset = rospy.ServiceProxy(N + '/reset', Trigger)
        cls.pause = rospy.ServiceProxy(N + '/pause', SetBool)
        cls.state = util.state_listener()
        cls.clock = util.Latest('/clock', Clock)
        cls.full = util.Latest(N + '/interaction/update_full', InteractiveMarkerInit)
        cls.feedback = rospy.Publisher(N + '/interaction/feedback', Feedback, queue_size=50)
        deadline = time.time() + 20.0
        while cls.feedback.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.05)
        assert cls.feedback.get_num_connections() > 0, 'the server does not listen to feedback'
        assert cls.state.wait_next(20.0) is not None

    def setUp(self):
        self.pause(False)
        self.reset()

    def send(self, event, marker='cloth', pose=None, point=None, entry=0, frame='world'):
        f = util.feedback(event, pose, point, entry, marker, frame)
        self.feedback.publish(f)

    def wait_state(self, pred, timeout=10.0):
        s = self.state.wait_next(timeout, pred)
        self.assertIsNotNone(s, 'condition never met on ~state')
        return s

    def test_clock_starts_above_one_second(self):
        c = self.clock.wait_next(5.0)
        self.assertIsNotNone(c, 'no /clock')
        self.assertGreater(c.clock.to_sec(), 1.0)
        c2 = self.clock.wait_next(5.0, lambda m: m.clock > c.clock)
        self.assertIsNotNone(c2, '/clock does not advance')
        s = self.state.wait_next(5.0)
        self.assertGreater(s.header.stamp.to_sec(), 1.0)

    def test_server_offers_body_and_pin_handles(self):
        # update_full (latched) lists every marker the server offers: keep them few.
        full = self.full.wait_next(10.0)
        self.assertIsNotNone(full, 'no ~interaction/update_full')
        names = {m.name for m in full.markers}
        self.assertEqual(len(names), 3, names)
        for m in full.markers:
            self.assertEqual(m.header.frame_id, 'world')
        self.assertIn('cloth', names)
        self.assertIn('cloth/pin/0', names)
        self.assertIn('cloth/pin/19', names)

    def test_drag_moves_nearest_node(self):
        self.pause(True)
        s = self.wait_state(lambda m: m.paused)
        node = 399  # the free corner
        p = s.positions[node]
        self.send(Feedback.MOUSE_DOWN, point=Point(p.x + 0.004, p.y - 0.003, p.z))
        self.wait_state(lambda m: m.grabbed[node])
        self.pause(False)
        for k in range(1, 11):
            self.send(Feedback.POSE_UPDATE, pose=pose_at(0.0, -0.02 * k, 0.03 * k))
            time.sleep(0.02)
        target = (p.x, p.y - 0.2, p.z + 0.3)
        s = self.wait_state(lambda m: abs(m.positions[node].z - target[2]) < 1e-9)
        self.assertAlmostEqual(s.positions[node].x, target[0], places=9)
        self.assertAlmostEqual(s.positions[node].y, target[1], places=9)
        self.assertTrue(s.grabbed[node])
        self.assertEqual(sum(s.grabbed), 1, 'only the nearest node follows the mouse')
        self.send(Feedback.MOUSE_UP, pose=pose_at(0.0, -0.2, 0.3))
        s = self.wait_state(lambda m: not m.grabbed[node])
        self.wait_state(lambda m: abs(m.positions[node].z - target[2]) > 1e-3)  # falls again

    def test_menu_pin_unpin_cut_release(self):
        self.pause(True)
        s = self.wait_state(lambda m: m.paused)
        node = 250
        p = s.positions[node]
        self.send(Feedback.MENU_SELECT, point=p, entry=PIN_HERE)
        self.wait_state(lambda m: m.pinned[node])
        self.send(Feedback.MENU_SELECT, point=Point(p.x, p.y, p.z + 0.01), entry=UNPIN)
        self.wait_state(lambda m: not m.pinned[node])
        self.send(Feedback.MOUSE_DOWN, point=s.positions[300])
        self.wait_state(lambda m: m.grabbed[300])
        self.send(Feedback.MENU_SELECT, point=p, entry=RELEASE)
        self.wait_state(lambda m: not any(m.grabbed))
        self.send(Feedback.MOUSE_UP)
        self.send(Feedback.MENU_SELECT, point=p, entry=CUT_HERE)
        s2 = self.wait_state(lambda m: not m.alive[node])
        self.assertEqual(s2.live_nodes, s.live_nodes - 1)

    def test_pin_handle_moves_pin(self):
        s = self.wait_state(lambda m: m.pinned[0])
        p0 = s.positions[0]
        self.send(Feedback.MOUSE_DOWN, marker='cloth/pin/0', pose=pose_at(p0.x, p0.y, p0.z),
                  point=p0)
        self.send(Feedback.POSE_UPDATE, marker='cloth/pin/0',
                  pose=pose_at(p0.x - 0.1, p0.y, p0.z + 0.1))
        self.send(Feedback.MOUSE_UP, marker='cloth/pin/0',
                  pose=pose_at(p0.x - 0.1, p0.y, p0.z + 0.1))
        s = self.wait_state(lambda m: abs(m.positions[0].z - (p0.z + 0.1)) < 1e-9)
        self.assertAlmostEqual(s.positions[0].x, p0.x - 0.1, places=9)
        self.assertTrue(s.pinned[0])

    def test_feedback_for_unknown_marker_is_ignored(self):
        s = self.wait_state(lambda m: True)
        self.send(Feedback.MOUSE_DOWN, marker='nobody', point=s.positions[5])
        self.send(Feedback.MENU_SELECT, marker='nobody', point=s.positions[5], entry=CUT_HERE)
        time.sleep(0.5)
        s2 = self.wait_state(lambda m: True)
        self.assertFalse(any(s2.grabbed))
        self.assertTrue(all(s2.alive))

    def test_malformed_feedback_is_refused_and_never_republished(self):
        # Anyone may publish feedback. Each of these would grab node 5 if it were accepted; the
        # last, valid one does, which shows the others were refused and not just slow.
        updates = []
        sub = rospy.Subscriber(N + '/interaction/update', InteractiveMarkerUpdate,
                               updates.append, queue_size=100)
        time.sleep(0.3)
        s = self.wait_state(lambda m: True)
        point = s.positions[5]
        nan, inf = float('nan'), float('inf')
        bad_quaternion = pose_at(0.0, 0.0, 0.0)
        bad_quaternion.orientation.w = 0.0
        bad = [dict(pose=pose_at(nan, 0.0, 0.0), point=point),
               dict(pose=pose_at(0.0, 2e9, 0.0), point=point),
               dict(pose=bad_quaternion, point=point),
               dict(point=Point(inf, point.y, point.z)),
               dict(point=point, frame='some_other_frame')]
        for kw in bad:
            self.send(Feedback.MOUSE_DOWN, **kw)
        # A pose update carrying NaN: the server copies it into its next update unless the node
        # puts its own pose back.
        self.send(Feedback.POSE_UPDATE, pose=pose_at(nan, nan, 0.0))
        nan_orientation = pose_at(0.0, 0.0, 0.0)
        nan_orientation.orientation.x = nan
        self.send(Feedback.POSE_UPDATE, pose=nan_orientation)
        time.sleep(1.0)
        s2 = self.wait_state(lambda m: True)
        self.assertFalse(any(s2.grabbed), 'malformed feedback grabbed a node')
        self.send(Feedback.MOUSE_DOWN, point=point)
        self.wait_state(lambda m: m.grabbed[5])
        self.send(Feedback.MOUSE_UP)
        time.sleep(0.3)
        sub.unregister()
        self.assertTrue(updates, 'no ~interaction/update received')
        poses = [p for u in updates
                 for p in [m.pose for m in u.markers] + [q.pose for q in u.poses]]
        # Keep-alive updates carry no pose: the drags above must have produced some.
        self.assertTrue(poses, 'no pose in any ~interaction/update')
        for p in poses:
            self.assertTrue(util.finite_point(p.position), 'non-finite position republished')
            q = p.orientation
            self.assertAlmostEqual(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w, 1.0, places=3,
                                   msg='non-unit or non-finite orientation republished')


if __name__ == '__main__':
    rospy.init_node('test_interaction')
    rostest.rosrun('mass_spring_sim', 'interaction', InteractionTest)
