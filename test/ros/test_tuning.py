#!/usr/bin/python3
"""Live tuning with dynamic_reconfigure (~tuning, ~tuning/<body>) on test/ros/scenes/tuning.yaml:
stiffness_scale s divides the critical step by sqrt(s), the substeps follow the safety factor,
environmental damping c makes the cloth's velocity decay as exp(-c t), the integrator shows in
the diagnostics, paused stops the simulated time, ~pause and ~set_integrator show on ~tuning,
and a rejected request changes nothing, is reported, and the config shows the values in force."""
import math
import os
import sys
import time
import unittest

import dynamic_reconfigure.client
import rosgraph
import rospy
import rostest
import rospkg
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Log
from std_srvs.srv import SetBool, Trigger

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402
from mass_spring_sim.srv import LoadScene, SetIntegrator, Step  # noqa: E402

N = util.NODE
SCENES = os.path.join(rospkg.RosPack().get_path('mass_spring_sim'), 'test', 'ros', 'scenes')
OUTER_STEP = 0.01  # ~outer_step in tuning.test [s]


def cloth_vx(state):
    first, end = util.body_slice(state, 'cloth')
    return sum(v.x for v in state.velocities[first:end]) / (end - first)


def diagnostic_value(array, key):
    for status in array.status:
        if status.name.endswith('simulation'):
            for kv in status.values:
                if kv.key == key:
                    return kv.value
    return None


def number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def wait_config(client, key, value, timeout=5.0):
    """The client's latest config (from parameter_updates) once `key` shows `value`."""
    deadline = time.time() + timeout
    config = client.get_configuration(1.0)
    while time.time() < deadline and (config is None or config[key] != value):
        time.sleep(0.05)
        config = client.get_configuration(1.0)
    return config


def services_of_node():
    _, _, services = rosgraph.Master('/test_tuning').getSystemState()
    return [name for name, _ in services]


class TuningTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        for s in ('pause', 'step', 'reset', 'set_integrator', 'load_scene',
                  'tuning/set_parameters', 'tuning/cloth/set_parameters',
                  'tuning/rope/set_parameters'):
            util.wait_for_service(N + '/' + s)
        cls.pause = rospy.ServiceProxy(N + '/pause', SetBool)
        cls.step = rospy.ServiceProxy(N + '/step', Step)
        cls.reset = rospy.ServiceProxy(N + '/reset', Trigger)
        cls.set_integrator = rospy.ServiceProxy(N + '/set_integrator', SetIntegrator)
        cls.load = rospy.ServiceProxy(N + '/load_scene', LoadScene)
        cls.tuning = dynamic_reconfigure.client.Client(N + '/tuning', timeout=20)
        cls.cloth = dynamic_reconfigure.client.Client(N + '/tuning/cloth', timeout=20)
        cls.rope = dynamic_reconfigure.client.Client(N + '/tuning/rope', timeout=20)
        cls.state = util.state_listener()
        cls.events = util.EventListener()
        cls.rosout = util.Collector('/rosout', Log, keep=lambda m: m.name == N)
        cls.diag = util.Latest('/diagnostics', DiagnosticArray)
        assert cls.state.wait_next(20.0) is not None, 'no ~state'

    def tearDown(self):
        # Every case leaves the scene's values in force, running.
        self.cloth.update_configuration({'stiffness_scale': 1.0, 'damping_scale': 1.0})
        self.rope.update_configuration({'stiffness_scale': 1.0, 'damping_scale': 1.0})
        self.tuning.update_configuration({'environment_damping': 0.0, 'safety_factor': 0.9,
                                          'integrator': 'central_difference', 'paused': False})

    def paused_state(self):
        res = self.tuning.update_configuration({'paused': True})
        self.assertTrue(res['paused'])
        return self.state.wait_next(5.0, lambda m: m.paused)

    def test_a_configs_show_the_scene_values(self):
        g = self.tuning.get_configuration(5.0)
        self.assertEqual(g['environment_damping'], 0.0)
        self.assertEqual(g['safety_factor'], 0.9)
        self.assertEqual(g['integrator'], 'central_difference')
        self.assertFalse(g['paused'])
        for client in (self.cloth, self.rope):
            c = client.get_configuration(5.0)
            self.assertEqual(c['stiffness_scale'], 1.0)
            self.assertEqual(c['damping_scale'], 1.0)

    def test_b_stiffness_scale_divides_the_critical_step_by_its_root(self):
        s0 = self.paused_state()
        self.assertIsNotNone(s0)
        dt0 = s0.critical_time_step
        self.assertTrue(0.0 < dt0 < 1e-3, dt0)
        since = time.time()
        res = self.cloth.update_configuration({'stiffness_scale': 4.0})
        self.assertEqual(res['stiffness_scale'], 4.0)
        self.assertEqual(res['damping_scale'], 1.0)
        s1 = self.state.wait_next(5.0, lambda m: m.critical_time_step != dt0)
        self.assertIsNotNone(s1, 'the critical step did not change')
        # No damping anywhere (xi = 0): dt_cr = 2 / omega_max and omega_max ~ sqrt(k).
        self.assertAlmostEqual(s1.critical_time_step / dt0, 1.0 / math.sqrt(4.0), delta=1e-9)
        e = self.events.wait_for(lambda e: e.what == 'spring_scale' and e.body == 'cloth' and
                                 list(e.values) == [4.0, 1.0] and
                                 e.header.stamp.to_sec() >= since - 1.0, 5.0)
        self.assertIsNotNone(e, 'no spring_scale event')
        # The rope is 80 000 times softer: scaling it leaves the cloth's limit alone.
        self.rope.update_configuration({'stiffness_scale': 9.0})
        s2 = self.state.wait_next(5.0)
        self.assertAlmostEqual(s2.critical_time_step / s1.critical_time_step, 1.0, delta=1e-12)
        # The next outer step splits into n = ceil(outer / (safety_factor dt_cr)) substeps.
        for safety in (0.9, 0.45):
            self.tuning.update_configuration({'safety_factor': safety})
            self.assertTrue(self.step(1).success)
            s = self.state.wait_next(5.0, lambda m: m.step > s2.step and
                                     m.substeps == math.ceil(
                                         OUTER_STEP / (safety * m.critical_time_step) - 1e-9))
            self.assertIsNotNone(s, 'substeps do not follow safety_factor %g' % safety)
            self.assertAlmostEqual(s.time_step * s.substeps, OUTER_STEP, delta=1e-15)
            self.assertLessEqual(s.time_step, safety * s.critical_time_step)
            s2 = s
        # Back to 1: the scene's critical step.
        self.cloth.update_configuration({'stiffness_scale': 1.0})
        self.rope.update_configuration({'stiffness_scale': 1.0})
        s3 = self.state.wait_next(5.0, lambda m: m.critical_time_step > s1.critical_time_step)
        self.assertAlmostEqual(s3.critical_time_step / dt0, 1.0, delta=1e-12)

    def test_c_environment_damping_decays_the_velocity(self):
        self.assertTrue(self.reset().success)  # the cloth at 1 m/s again (reset keeps tuning)

        def ratio_over(seconds):
            a = self.state.wait_next(5.0)
            b = self.state.wait_next(10.0, lambda m: m.sim_time > a.sim_time + seconds)
            self.assertIsNotNone(b)
            return cloth_vx(b) / cloth_vx(a), b.sim_time - a.sim_time

        r, _ = ratio_over(0.2)
        self.assertAlmostEqual(r, 1.0, delta=1e-9)  # no damping: a rigid translation keeps going
        c = 2.0
        self.assertEqual(self.tuning.update_configuration({'environment_damping': c})
                         ['environment_damping'], c)
        self.state.wait_next(5.0)
        r, dt = ratio_over(0.3)
        # dv/dt = -c v  =>  v(t2) / v(t1) = exp(-c (t2 - t1)) (the centred scheme is within
        # (c dt)^2 / 12 of it per step).
        self.assertAlmostEqual(r, math.exp(-c * dt), delta=1e-4 * math.exp(-c * dt))
        d = self.diag.wait_next(5.0, lambda a: number(
            diagnostic_value(a, 'environment damping [1/s]')) == c)
        self.assertIsNotNone(d, 'the diagnostics do not show environment damping 2')

    def test_d_integrator_switch_shows_in_diagnostics_and_both_ways(self):
        res = self.tuning.update_configuration({'integrator': 'rk4'})
        self.assertEqual(res['integrator'], 'rk4')
        self.assertIsNotNone(self.events.wait_for(
            lambda e: e.what == 'set_integrator' and e.detail == 'rk4', 5.0))
        self.assertIsNotNone(self.diag.wait_next(
            5.0, lambda a: diagnostic_value(a, 'integrator') == 'rk4'), 'diagnostics: not rk4')
        s = self.state.wait_next(5.0, lambda m: m.step > 0)
        self.assertEqual(s.instability_events, 0)
        # The service switches back; ~tuning shows it (dynparam reads this).
        self.assertTrue(self.set_integrator('velocity_verlet').success)
        self.assertEqual(wait_config(self.tuning, 'integrator', 'velocity_verlet')['integrator'],
                         'velocity_verlet')
        self.assertIsNotNone(self.diag.wait_next(
            5.0, lambda a: diagnostic_value(a, 'integrator') == 'velocity_verlet'))

    def test_e_paused_stops_time_and_pause_service_shows_on_tuning(self):
        s = self.paused_state()
        self.assertIsNotNone(s)
        later = self.state.wait_next(5.0, lambda m: m.header.seq > s.header.seq + 5)
        self.assertEqual(later.sim_time, s.sim_time)
        self.assertEqual(later.step, s.step)
        self.assertIsNotNone(self.events.wait_for(lambda e: e.what == 'pause', 5.0))
        self.assertTrue(self.pause(False).success)
        self.assertFalse(wait_config(self.tuning, 'paused', False)['paused'])
        running = self.state.wait_next(5.0, lambda m: m.sim_time > s.sim_time)
        self.assertIsNotNone(running, 'the simulation did not resume')
        self.assertFalse(running.paused)

    def test_f_rejected_requests_change_nothing_and_are_reported(self):
        s0 = self.paused_state()
        global_cases = [
            ({'safety_factor': 1.5}, 'safety_factor: must be in (0, 1], got 1.5'),
            ({'environment_damping': -1.0}, 'environment_damping: must be >= 0 1/s, got -1'),
            ({'integrator': 'euler_forward'}, "integrator: unknown integrator 'euler_forward'"),
            # One bad field: the good one is not applied either.
            ({'environment_damping': 3.0, 'safety_factor': 0.0},
             'safety_factor: must be in (0, 1], got 0'),
        ]
        body_cases = [
            ({'stiffness_scale': -1.0}, 'stiffness_scale: must be > 0, got -1'),
            ({'stiffness_scale': float('nan')}, 'stiffness_scale: must be > 0, got nan'),
            ({'damping_scale': -0.5, 'stiffness_scale': 2.0}, 'damping_scale: must be >= 0'),
            ({'stiffness_scale': 2e6}, 'stiffness_scale: must be at most 1e+06'),
        ]
        n_events = len(self.events.all)
        for change, needle in global_cases:
            res = self.tuning.update_configuration(dict(change))
            self.assertEqual((res['environment_damping'], res['safety_factor'], res['integrator']),
                             (0.0, 0.9, 'central_difference'), change)
            self.assertIsNotNone(self.rosout.wait_for(
                lambda m, n=needle: '~tuning rejected: ' + n in m.msg, 5.0), needle)
        for change, needle in body_cases:
            res = self.cloth.update_configuration(dict(change))
            self.assertEqual((res['stiffness_scale'], res['damping_scale']), (1.0, 1.0), change)
            self.assertIsNotNone(self.rosout.wait_for(
                lambda m, n=needle: '~tuning/cloth rejected: ' + n in m.msg, 5.0), needle)
        self.assertIsNotNone(self.diag.wait_next(5.0, lambda a: 'at most 1e+06' in (
            diagnostic_value(a, 'last rejected tuning') or '')))
        s1 = self.state.wait_next(5.0, lambda m: m.header.seq > s0.header.seq + 2)
        self.assertEqual(s1.state_hash, s0.state_hash)
        self.assertEqual(s1.critical_time_step, s0.critical_time_step)
        self.assertEqual(s1.time_step, s0.time_step)
        applied = [e for e in self.events.all[n_events:] if e.what in (
            'spring_scale', 'environment_damping', 'safety_factor', 'set_integrator')]
        self.assertEqual(applied, [])  # nothing applied

    def test_z_load_scene_rebuilds_the_servers(self):
        res = self.load(os.path.join(SCENES, 'hanging_cloth.yaml'))
        self.assertTrue(res.success, res.message)
        try:
            self.assertEqual(wait_config(self.tuning, 'environment_damping', 4.0)
                             ['environment_damping'], 4.0)
            services = services_of_node()
            self.assertIn(N + '/tuning/cloth/set_parameters', services)
            self.assertNotIn(N + '/tuning/rope/set_parameters', services)
        finally:
            self.assertTrue(self.load(os.path.join(SCENES, 'tuning.yaml')).success)
        util.wait_for_service(N + '/tuning/rope/set_parameters')
        self.assertEqual(wait_config(self.tuning, 'environment_damping', 0.0)
                         ['environment_damping'], 0.0)


if __name__ == '__main__':
    rospy.init_node('test_tuning')
    rostest.rosrun('mass_spring_sim', 'tuning', TuningTest)
