#!/usr/bin/python3
"""Grasps and obstacles that follow tf (a moving frame from moving_frame.py), obstacle markers,
tearing events and the state hash."""
import os
import sys
import threading
import time
import unittest

import rospy
import rostest
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402
from mass_spring_sim.srv import Attach, Cut, Detach  # noqa: E402

N = util.NODE
CORNER = 15  # free bottom corner of the 4 x 4 cloth


class Frames(object):
    """Latest x of each tf frame broadcast by moving_frame.py."""

    def __init__(self):
        self._lock = threading.Lock()
        self.x = {}
        self.sub = rospy.Subscriber('/tf', TFMessage, self._cb, queue_size=50)

    def _cb(self, msg):
        with self._lock:
            for t in msg.transforms:
                self.x[t.child_frame_id] = t.transform.translation.x

    def get(self, name):
        with self._lock:
            return self.x.get(name)


class TfToolsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        for s in ('attach', 'detach', 'reset', 'cut'):
            util.wait_for_service(N + '/' + s)
        cls.cut = rospy.ServiceProxy(N + '/cut', Cut)
        cls.attach = rospy.ServiceProxy(N + '/attach', Attach)
        cls.detach = rospy.ServiceProxy(N + '/detach', Detach)
        cls.reset = rospy.ServiceProxy(N + '/reset', Trigger)
        cls.state = util.state_listener()
        cls.markers = util.markers_listener()
        cls.frames = Frames()
        cls.events = util.EventListener()
        assert cls.state.wait_next(20.0) is not None, 'no ~state'
        deadline = time.time() + 20.0
        while cls.frames.get('tool') is None and time.time() < deadline:
            time.sleep(0.05)
        assert cls.frames.get('tool') is not None, 'no moving tf frame'
        while cls.events.sub.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.05)
        # The node's own tf listener connects on its own schedule: wait until it sees the frames
        # (the probe obstacle, at x = 2 +- 0.1 m in its frame, has left the origin).
        def probe_seen(m):
            return any(k.ns == 'obstacles' and k.id == 0 and k.pose.position.x > 1.5
                       for k in m.markers)
        assert cls.markers.wait_next(20.0, probe_seen) is not None, 'the node sees no tf'

    def setUp(self):
        self.mark = rospy.Time.now()  # events of this case are stamped after it
        self.assertTrue(self.reset().success)

    def corner_x(self):
        s = self.state.wait_next(5.0)
        first, _ = util.body_slice(s, 'cloth')
        return s.positions[first + CORNER].x, s

    def test_attached_node_follows_the_frame(self):
        res = self.attach('cloth', [CORNER], 'tool', 0.0)
        self.assertTrue(res.success, res.message)
        offsets, frame_xs = [], []
        t_end = time.time() + 4.0
        while time.time() < t_end:
            x, s = self.corner_x()
            first, _ = util.body_slice(s, 'cloth')
            self.assertTrue(s.grabbed[first + CORNER])
            fx = self.frames.get('tool')
            offsets.append(x - fx)
            frame_xs.append(fx)
            time.sleep(0.1)
        # The frame moved by more than 10 cm; the node kept its offset to it (up to the lag
        # between the tf and the state streams, at 0.1 m/s at most: ~1 cm).
        self.assertGreater(max(frame_xs) - min(frame_xs), 0.1)
        self.assertLess(max(offsets) - min(offsets), 0.03)
        res = self.detach('cloth', [CORNER])
        self.assertTrue(res.success, res.message)
        self.assertFalse(self.detach('cloth', [CORNER]).success)  # nothing attached any more
        s = self.state.wait_next(5.0, lambda m: not m.grabbed[util.body_slice(m, 'cloth')[0] + CORNER])
        self.assertIsNotNone(s, 'the node was not released')

    def test_detach_force(self):
        res = self.attach('cloth', [CORNER], 'tool', 1e-6)  # any load exceeds 1 micronewton
        self.assertTrue(res.success, res.message)
        e = self.events.wait_for(lambda e: e.what == 'detach' and 'detach_force' in e.detail
                                 and e.header.stamp >= self.mark, 10.0)
        self.assertIsNotNone(e, 'not released by detach_force')
        self.assertEqual(list(e.nodes), [CORNER])

    def test_a_cut_attached_node_leaves_the_others_to_release(self):
        # Attached, then one of them cut: ~detach releases the other, by one release command
        # (the one a replay applies for the event), and the event names only the released node.
        res = self.attach('cloth', [14, CORNER], 'tool', 0.0)
        self.assertTrue(res.success, res.message)
        self.assertTrue(self.cut('cloth', [CORNER]).success)
        res = self.detach('cloth', [])
        self.assertTrue(res.success, res.message)
        e = self.events.wait_for(lambda e: e.what == 'detach' and e.header.stamp >= self.mark, 10.0)
        self.assertIsNotNone(e, 'no detach event')
        self.assertEqual(list(e.nodes), [14])
        s = self.state.wait_next(5.0, lambda m: not m.grabbed[util.body_slice(m, 'cloth')[0] + 14])
        self.assertIsNotNone(s, 'node 14 was left grabbed')

    def test_invalid_attach(self):
        for args in (('cloth', [CORNER], 'no_such_frame', 0.0), ('cloth', [999], 'tool', 0.0),
                     ('nobody', [0], 'tool', 0.0), ('cloth', [], 'tool', 0.0),
                     ('cloth', [CORNER], 'tool', -1.0), ('cloth', [CORNER, CORNER], 'tool', 0.0)):
            res = self.attach(*args)
            self.assertFalse(res.success, repr(args))
            self.assertTrue(res.message)
        s = self.state.wait_next(5.0)
        self.assertFalse(any(s.grabbed), 'a refused attach grabbed something')

    def test_obstacles_follow_tf_and_have_markers(self):
        xs, frame_xs = [], []
        t_end = time.time() + 4.0
        while time.time() < t_end:
            m = self.markers.wait_next(5.0)
            obstacles = {k.id: k for k in m.markers if k.ns == 'obstacles'}
            self.assertEqual(obstacles[0].type, Marker.SPHERE)       # probe
            self.assertEqual(obstacles[3].type, Marker.CUBE)         # floor
            self.assertEqual(obstacles[6].type, Marker.CYLINDER)     # bar
            self.assertEqual(obstacles[7].type, Marker.SPHERE)
            self.assertEqual(obstacles[8].type, Marker.SPHERE)
            self.assertAlmostEqual(obstacles[0].scale.x, 0.1)
            self.assertAlmostEqual(obstacles[6].scale.z, 0.5)
            self.assertAlmostEqual(obstacles[3].pose.position.z, -5.0)
            xs.append(obstacles[0].pose.position.x)
            frame_xs.append(self.frames.get('probe'))
            time.sleep(0.1)
        self.assertGreater(max(xs) - min(xs), 0.1)  # the probe moved with its frame
        diffs = [a - b for a, b in zip(xs, frame_xs)]
        self.assertLess(max(abs(d) for d in diffs), 0.03)

    def test_tear_event(self):
        # The rope's first spring is stretched far beyond tear_strain by the weight below it.
        e = self.events.wait_for(lambda e: e.what == 'tear' and e.header.stamp >= self.mark, 10.0)
        self.assertIsNotNone(e, 'no tear event')
        self.assertTrue(e.detail.startswith('springs='))
        s = self.state.wait_next(5.0)
        self.assertNotEqual(s.state_hash, 0)


if __name__ == '__main__':
    rospy.init_node('test_tf_tools')
    rostest.rosrun('mass_spring_sim', 'tf_tools', TfToolsTest)
