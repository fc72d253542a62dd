#!/usr/bin/python3
"""~drag_mode paper: a press on the cloth picks the node nearest the ray from the camera (the tf
frame rviz_camera) through the pointer's 3-D point, not the node nearest that point, and moves
it exactly to the pointer; the drag keeps it there; the menu picks by the same ray; a press on a
pinned node moves its pin."""
import os
import sys
import time
import unittest

import numpy as np
import rospy
import rostest
from geometry_msgs.msg import Point
from visualization_msgs.msg import InteractiveMarkerFeedback as Feedback

from mass_spring_sim.srv import Step

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402

N = util.NODE
EYE = np.array([0.5, -2.0, 3.0])  # paper_drag.test's rviz_camera
COLS = 20
PIN_HERE = 1


class PaperDragTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.state = util.state_listener()
        util.wait_for_service(N + '/step')
        cls.step = rospy.ServiceProxy(N + '/step', Step)
        cls.feedback = rospy.Publisher(N + '/interaction/feedback', Feedback, queue_size=50)
        deadline = time.time() + 20.0
        while cls.feedback.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.05)
        assert cls.feedback.get_num_connections() > 0, 'the server does not listen to feedback'
        assert cls.state.wait_next(20.0) is not None
        time.sleep(1.0)  # the node's tf listener has the static camera frame

    def hit_point(self, s, row, col):
        """A point 0.1 m in front of node (row, col) towards the camera, as rviz reports it on the
        click sphere there: the ray passes through (row, col), but other nodes are nearer."""
        on_ray = row * COLS + col
        p = s.positions[on_ray]
        x = np.array([p.x, p.y, p.z])
        hit = x + 0.1 * (EYE - x) / np.linalg.norm(EYE - x)
        dist = [np.linalg.norm(np.array([q.x, q.y, q.z]) - hit) for q in s.positions]
        self.assertNotEqual(int(np.argmin(dist)), on_ray, 'the set-up: offset picks another')
        return on_ray, Point(*hit)

    def test_press_picks_the_node_on_the_ray_and_snaps_it_to_the_pointer(self):
        s = self.state.wait_next(5.0, lambda m: m.paused)
        self.assertIsNotNone(s, 'the node is not paused')
        node, hit = self.hit_point(s, 10, 5)
        self.feedback.publish(util.feedback(Feedback.MOUSE_DOWN, point=hit))
        s = self.state.wait_next(10.0, lambda m: any(m.grabbed))
        self.assertIsNotNone(s, 'nothing grabbed')
        self.assertEqual([k for k, g in enumerate(s.grabbed) if g], [node])
        self.assertTrue(self.step(steps=1).success)  # the grabbed node goes to its target
        s = self.state.wait_next(10.0, lambda m: m.positions[node].x == hit.x)
        self.assertIsNotNone(s, 'the grabbed node is not at the pointer after a step')
        p = s.positions[node]
        self.assertEqual((p.x, p.y, p.z), (hit.x, hit.y, hit.z))  # exactly at the pointer
        # rviz moves the marker by the pointer's motion: the node stays under the pointer.
        self.feedback.publish(util.feedback(Feedback.POSE_UPDATE,
                                            pose=util.pose_at(0.1, 0.0, 0.05)))
        want = (hit.x + 0.1, hit.y + 0.0, hit.z + 0.05)
        time.sleep(0.5)  # the feedback is taken before the step
        self.assertTrue(self.step(steps=1).success)
        s = self.state.wait_next(10.0, lambda m: m.positions[node].x == want[0])
        self.assertIsNotNone(s, 'the grabbed node did not follow the pointer')
        p = s.positions[node]
        self.assertEqual((p.x, p.y, p.z), want)
        self.feedback.publish(util.feedback(Feedback.MOUSE_UP, pose=util.pose_at(0.1, 0.0, 0.05)))
        self.assertIsNotNone(self.state.wait_next(10.0, lambda m: not any(m.grabbed)))
        # Pin here at the same kind of point pins the node on the ray too.
        s = self.state.wait_next(5.0)
        node, hit = self.hit_point(s, 12, 8)
        self.feedback.publish(util.feedback(Feedback.MENU_SELECT, point=hit, entry=PIN_HERE))
        s = self.state.wait_next(10.0, lambda m: m.pinned[node])
        self.assertIsNotNone(s, 'Pin here did not pin the node on the ray')
        self.assertEqual([k for k, p in enumerate(s.pinned) if p], [0, 19, node])
        # Pressed on the pinned node, a drag moves its pin: nothing grabbed, pinned where let go.
        pinned_at = s.positions[node]
        x = np.array([pinned_at.x, pinned_at.y, pinned_at.z])
        hit = Point(*(x + 0.1 * (EYE - x) / np.linalg.norm(EYE - x)))
        self.feedback.publish(util.feedback(Feedback.MOUSE_DOWN, point=hit))
        time.sleep(0.3)
        self.feedback.publish(util.feedback(Feedback.POSE_UPDATE,
                                            pose=util.pose_at(-0.2, 0.0, 0.3)))
        self.feedback.publish(util.feedback(Feedback.MOUSE_UP, pose=util.pose_at(-0.2, 0.0, 0.3)))
        time.sleep(0.5)
        self.assertTrue(self.step(steps=5).success)
        want = (hit.x - 0.2, hit.y + 0.0, hit.z + 0.3)
        s = self.state.wait_next(10.0, lambda m: m.positions[node].z == want[2])
        self.assertIsNotNone(s, 'the pin did not move to the pointer')
        p = s.positions[node]
        self.assertEqual((p.x, p.y, p.z), want)
        self.assertTrue(s.pinned[node])
        self.assertFalse(any(s.grabbed))


if __name__ == '__main__':
    rospy.init_node('test_paper_drag')
    rostest.rosrun('mass_spring_sim', 'paper_drag', PaperDragTest)
