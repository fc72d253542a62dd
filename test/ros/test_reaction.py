#!/usr/bin/python3
"""~reaction/<body>/pins: a small damped cloth at rest loads its pins with its weight (0.1 %);
~reaction/<body>/grab appears once a node is grabbed; ~reaction/<body>/<obstacle>: the same
cloth lying on a table (another scene, ~load_scene) loads the table with its weight;
~reaction/<body>/<other body>: a sheet resting on a pinned floor loads it with its weight on
average, and the floor holds it up with as much."""
import math
import os
import sys
import unittest

import rospy
import rostest
from geometry_msgs.msg import Point, WrenchStamped

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402
from mass_spring_sim.srv import Grab, LoadScene, Release  # noqa: E402

N = util.NODE
WEIGHT_N = 0.1 * 9.81  # test/ros/scenes/hanging_cloth.yaml: mass 0.1 kg, g = 9.81 m/s^2


class ReactionTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.state = util.state_listener()
        cls.pins = util.Latest(N + '/reaction/cloth/pins', WrenchStamped)
        cls.grab_load = util.Latest(N + '/reaction/cloth/grab', WrenchStamped)
        assert cls.state.wait_next(20.0) is not None, 'no ~state'

    def test_a_pins_carry_the_weight_at_rest(self):
        at_rest = self.state.wait_next(60.0, lambda m: m.kinetic_energy < 1e-12)
        self.assertIsNotNone(at_rest, 'the cloth did not settle')
        w = self.pins.wait_next(5.0)
        self.assertIsNotNone(w, 'no reaction on the pins')
        self.assertEqual(w.header.frame_id, 'world')
        f = w.wrench.force
        self.assertAlmostEqual(-f.z, WEIGHT_N, delta=1e-3 * WEIGHT_N)
        self.assertLess(math.hypot(f.x, f.y), 1e-3 * WEIGHT_N)
        self.assertTrue(all(math.isfinite(v) for v in (w.wrench.torque.x, w.wrench.torque.y,
                                                       w.wrench.torque.z)))

    def test_b_grab_group(self):
        s = self.state.wait_next(5.0)
        p = s.positions[15]  # the free bottom corner
        grab = rospy.ServiceProxy(N + '/grab', Grab)
        self.assertTrue(grab('cloth', 15, Point(p.x, p.y, p.z)).success)
        w = self.grab_load.wait_next(10.0)
        self.assertIsNotNone(w, 'no reaction on the grabbed node')
        self.assertTrue(math.isfinite(w.wrench.force.z))
        self.assertTrue(rospy.ServiceProxy(N + '/release', Release)('cloth', 15).success)

    def test_c_contact_load_on_the_table(self):
        table = util.Latest(N + '/reaction/cloth/table', WrenchStamped)
        util.wait_for_service(N + '/load_scene')
        r = rospy.ServiceProxy(N + '/load_scene', LoadScene)(
            'package://mass_spring_sim/test/ros/scenes/cloth_on_table.yaml')
        self.assertTrue(r.success, r.message)
        at_rest = self.state.wait_next(60.0, lambda m: m.kinetic_energy < 1e-12)
        self.assertIsNotNone(at_rest, 'the cloth did not settle on the table')
        w = table.wait_next(10.0)
        self.assertIsNotNone(w, 'no contact reaction on the table')
        self.assertEqual(w.header.frame_id, 'world')
        f = w.wrench.force
        self.assertAlmostEqual(-f.z, WEIGHT_N, delta=1e-3 * WEIGHT_N)
        self.assertLess(math.hypot(f.x, f.y), 1e-3 * WEIGHT_N)

    def test_d_body_load_on_the_floor(self):
        on_floor = util.Latest(N + '/reaction/sheet/floor', WrenchStamped)
        on_sheet = util.Latest(N + '/reaction/floor/sheet', WrenchStamped)
        r = rospy.ServiceProxy(N + '/load_scene', LoadScene)(
            'package://mass_spring_sim/test/ros/scenes/sheet_on_floor.yaml')
        self.assertTrue(r.success, r.message)
        weight = 0.05 * 9.81  # the sheet's
        settled = self.state.wait_next(60.0, lambda m: m.sim_time > 3.5)
        self.assertIsNotNone(settled, 'the scene did not reach 3.5 s')
        forces = []
        for _ in range(40):
            w = on_floor.wait_next(10.0)
            self.assertIsNotNone(w, 'no reaction of the sheet on the floor')
            self.assertEqual(w.header.frame_id, 'world')
            forces.append(w.wrench.force.z)
        mean = sum(forces) / len(forces)
        # One step's load is off by up to 25 %: 40 of them average to a few percent.
        self.assertAlmostEqual(-mean, weight, delta=0.05 * weight)
        back = on_sheet.wait_next(10.0)
        self.assertIsNotNone(back, 'no reaction of the floor on the sheet')
        self.assertGreater(back.wrench.force.z, 0.5 * weight)


if __name__ == '__main__':
    rospy.init_node('test_reaction')
    rostest.rosrun('mass_spring_sim', 'reaction', ReactionTest)
