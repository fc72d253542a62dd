#!/usr/bin/python3
"""~set_integrator: every known method switches live, an unknown name changes nothing; the
state hash in ~state stays put while paused and changes with a step."""
import os
import sys
import unittest

import rospy
import rostest
from std_srvs.srv import SetBool

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402
from mass_spring_sim.srv import SetIntegrator, Step  # noqa: E402

N = util.NODE
METHODS = ('symplectic_euler', 'velocity_verlet', 'rk4', 'implicit_euler', 'projective_dynamics',
           'vbd', 'bdf2', 'central_difference')


class IntegratorTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        util.wait_for_service(N + '/set_integrator')
        cls.set_integrator = rospy.ServiceProxy(N + '/set_integrator', SetIntegrator)
        cls.state = util.state_listener()
        assert cls.state.wait_next(20.0) is not None, 'no ~state'

    def assert_running(self):
        first = self.state.wait_next(5.0)
        later = self.state.wait_next(5.0, lambda m: m.step > first.step)
        self.assertIsNotNone(later, 'the simulation stopped')
        self.assertTrue(all(util.finite_point(p) for p in later.positions))
        self.assertEqual(later.instability_events, 0)

    def test_valid(self):
        for name in METHODS:
            res = self.set_integrator(name)
            self.assertTrue(res.success, name + ': ' + res.message)
            self.assertIn(name, res.message)
            self.assert_running()

    def test_invalid(self):
        for name in ('', 'euler_forward', 'RK4 '):
            res = self.set_integrator(name)
            self.assertFalse(res.success, repr(name))
            self.assertIn('integrator', res.message)
            self.assertIn('central_difference', res.message)  # lists the known ones
        self.assert_running()

    def test_state_hash(self):
        pause = rospy.ServiceProxy(N + '/pause', SetBool)
        self.assertTrue(pause(True).success)
        try:
            a = self.state.wait_next(5.0, lambda m: m.paused)
            b = self.state.wait_next(5.0, lambda m: m.header.seq > a.header.seq + 2)
            self.assertNotEqual(a.state_hash, 0)
            self.assertEqual(a.state_hash, b.state_hash)
            self.assertEqual(a.step, b.step)
            res = rospy.ServiceProxy(N + '/step', Step)(1)
            self.assertTrue(res.success, res.message)
            c = self.state.wait_next(5.0, lambda m: m.step > b.step)
            self.assertIsNotNone(c)
            self.assertNotEqual(c.state_hash, b.state_hash)
        finally:
            pause(False)


if __name__ == '__main__':
    rospy.init_node('test_integrator')
    rostest.rosrun('mass_spring_sim', 'integrator', IntegratorTest)
