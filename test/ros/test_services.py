#!/usr/bin/python3
"""Every service of mass_spring_node on valid and invalid input; bad input changes nothing."""
import math
import os
import subprocess
import sys
import time
import unittest

import rospy
import rostest
import rospkg
from geometry_msgs.msg import Point
from std_srvs.srv import SetBool, Trigger
from diagnostic_msgs.msg import DiagnosticArray
from tf2_msgs.msg import TFMessage

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402
from mass_spring_sim.msg import Event  # noqa: E402
from mass_spring_sim.srv import Cut, Grab, LoadScene, NearestNode, Pin, Release, Step  # noqa: E402

N = util.NODE
PKG = rospkg.RosPack().get_path('mass_spring_sim')
CLOTH = os.path.join(PKG, 'config', 'cloth.yaml')
CUBE = os.path.join(PKG, 'config', 'cube.yaml')


class ServicesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        for s in ('pin', 'grab', 'release', 'cut', 'nearest_node', 'step', 'load_scene', 'reset',
                  'pause'):
            util.wait_for_service(N + '/' + s)
        cls.pin = rospy.ServiceProxy(N + '/pin', Pin)
        cls.grab = rospy.ServiceProxy(N + '/grab', Grab)
        cls.release = rospy.ServiceProxy(N + '/release', Release)
        cls.cut = rospy.ServiceProxy(N + '/cut', Cut)
        cls.nearest = rospy.ServiceProxy(N + '/nearest_node', NearestNode)
        cls.step = rospy.ServiceProxy(N + '/step', Step)
        cls.load = rospy.ServiceProxy(N + '/load_scene', LoadScene)
        cls.reset = rospy.ServiceProxy(N + '/reset', Trigger)
        cls.pause = rospy.ServiceProxy(N + '/pause', SetBool)
        cls.state = util.state_listener()
        cls.events = util.Latest(N + '/events', Event)
        cls.diag = util.Latest('/diagnostics', DiagnosticArray)
        cls.tf = util.Latest('/tf', TFMessage)
        assert cls.state.wait_next(20.0) is not None, 'no ~state'

    def setUp(self):
        # Each case starts from the cloth scene, running, at its initial state.
        s = self.state.get()
        if s is None or list(s.body_names) != ['cloth']:
            self.assertTrue(self.load(CLOTH).success)
        self.pause(False)
        self.assertTrue(self.reset().success)

    def fresh_state(self, pred=None):
        # Published after this call (the node stamps ~state with ROS time when it publishes, and
        # serves services before publishing in the same loop iteration): a state already in
        # flight when a service returned is never taken for its result.
        since = rospy.Time.now()
        msg = self.state.wait_next(
            5.0, lambda m: m.header.stamp >= since and (pred is None or pred(m)))
        self.assertIsNotNone(msg, 'no new ~state')
        return msg

    def assert_fails(self, res, *words):
        self.assertFalse(res.success)
        self.assertTrue(res.message, 'an error must say what was wrong')
        for w in words:
            self.assertIn(w, res.message)

    # --- pin ------------------------------------------------------------------------------
    def test_pin_and_unpin(self):
        res = self.pin('cloth', [210], True, [])
        self.assertTrue(res.success, res.message)
        s = self.fresh_state(lambda m: m.pinned[210])
        self.assertTrue(s.pinned[210])
        res = self.pin('cloth', [210], False, [])
        self.assertTrue(res.success, res.message)
        self.fresh_state(lambda m: not m.pinned[210])

    def test_pin_moves_to_positions(self):
        target = Point(0.3, 0.3, 1.5)
        res = self.pin('cloth', [399], True, [target])
        self.assertTrue(res.success, res.message)
        s = self.fresh_state(lambda m: abs(m.positions[399].z - 1.5) < 1e-9)
        self.assertAlmostEqual(s.positions[399].x, 0.3, places=9)
        self.assertTrue(s.pinned[399])

    def test_pin_invalid(self):
        before = self.fresh_state()
        self.assert_fails(self.pin('nobody', [1], True, []), 'nobody')
        self.assert_fails(self.pin('cloth', [400], True, []), '400')
        self.assert_fails(self.pin('cloth', [-1], True, []))
        self.assert_fails(self.pin('cloth', [], True, []))
        self.assert_fails(self.pin('cloth', [1, 2], True, [Point(0, 0, 0)]), 'positions')
        self.assert_fails(self.pin('cloth', [1], True, [Point(float('nan'), 0, 0)]), 'positions')
        after = self.fresh_state()
        self.assertEqual(list(before.pinned), list(after.pinned))

    # --- grab / release ---------------------------------------------------------------------
    def test_grab_and_release(self):
        target = Point(0.9, 0.9, 1.2)
        res = self.grab('cloth', 399, target)
        self.assertTrue(res.success, res.message)
        s = self.fresh_state(lambda m: m.grabbed[399] and abs(m.positions[399].z - 1.2) < 1e-9)
        self.assertAlmostEqual(s.positions[399].x, 0.9, places=9)
        res = self.release('cloth', 399)
        self.assertTrue(res.success, res.message)
        self.fresh_state(lambda m: not m.grabbed[399])

    def test_grab_invalid(self):
        self.assert_fails(self.grab('nobody', 0, Point(0, 0, 0)), 'nobody')
        self.assert_fails(self.grab('cloth', 4000, Point(0, 0, 0)), '4000')
        self.assert_fails(self.grab('cloth', 5, Point(0, float('inf'), 0)), 'target')
        s = self.fresh_state()
        self.assertFalse(any(s.grabbed))

    def test_release_invalid(self):
        self.assert_fails(self.release('cloth', 7), 'not grabbed')
        self.assert_fails(self.release('nobody', 7), 'nobody')
        self.assert_fails(self.release('cloth', -3))

    # --- cut --------------------------------------------------------------------------------
    def test_cut(self):
        before = self.fresh_state()
        res = self.cut('cloth', [210])
        self.assertTrue(res.success, res.message)
        # An interior node of a cloth with edges and shear springs: 4 edges + 4 diagonals.
        self.assertEqual(res.springs_removed, 8)
        after = self.fresh_state(lambda m: not m.alive[210])
        self.assertEqual(after.live_springs, before.live_springs - 8)
        self.assertEqual(after.live_nodes, before.live_nodes - 1)

    def test_cut_invalid(self):
        before = self.fresh_state()
        self.assert_fails(self.cut('cloth', [400]), '400')
        self.assert_fails(self.cut('cloth', []))
        self.assert_fails(self.cut('nobody', [3]), 'nobody')
        self.assertTrue(self.cut('cloth', [3]).success)
        self.assert_fails(self.cut('cloth', [3]), 'cut')  # already cut
        after = self.fresh_state()
        self.assertEqual(after.live_nodes, before.live_nodes - 1)

    # --- nearest_node -----------------------------------------------------------------------
    def test_nearest_node(self):
        self.pause(True)
        s = self.fresh_state(lambda m: m.paused)
        p = s.positions[57]
        res = self.nearest(Point(p.x, p.y, p.z + 1e-4))
        self.assertTrue(res.success, res.message)
        self.assertEqual(res.body, 'cloth')
        self.assertEqual(res.node, 57)
        self.assertAlmostEqual(res.distance, 1e-4, places=7)

    def test_nearest_node_invalid(self):
        self.assert_fails(self.nearest(Point(float('nan'), 0, 0)), 'finite')

    # --- pause / step -----------------------------------------------------------------------
    def test_pause_and_step(self):
        self.assertTrue(self.pause(True).success)
        s0 = self.fresh_state(lambda m: m.paused)
        time.sleep(0.2)
        s1 = self.fresh_state()
        self.assertEqual(s0.sim_time, s1.sim_time, 'paused: time must not advance')
        res = self.step(10)
        self.assertTrue(res.success, res.message)
        self.assertEqual(res.steps_taken, 10)
        self.assertAlmostEqual(res.sim_time, s1.sim_time + 10 * s1.outer_step, places=9)
        s2 = self.fresh_state(lambda m: m.sim_time == res.sim_time)
        self.assertEqual(s2.step, s1.step + 10 * s1.substeps)
        self.assertTrue(self.pause(False).success)
        self.fresh_state(lambda m: m.sim_time > res.sim_time + 0.01)

    def test_step_invalid(self):
        self.assert_fails(self.step(5), 'pause')  # running
        self.pause(True)
        self.assert_fails(self.step(0), 'steps')
        self.assert_fails(self.step(-4), 'steps')
        self.assert_fails(self.step(10 ** 9), 'steps')

    # --- reset ------------------------------------------------------------------------------
    def test_reset(self):
        self.assertTrue(self.cut('cloth', [100]).success)
        self.fresh_state(lambda m: m.sim_time > 0.2)
        res = self.reset()
        self.assertTrue(res.success)
        s = self.fresh_state()
        self.assertLess(s.sim_time, 0.2)
        self.assertTrue(all(s.alive))
        self.assertEqual(s.instability_events, 0)

    # --- load_scene -------------------------------------------------------------------------
    def test_load_scene(self):
        res = self.load(CUBE)
        self.assertTrue(res.success, res.message)
        s = self.fresh_state(lambda m: list(m.body_names) == ['cube'])
        self.assertEqual(len(s.positions), 125)
        res = self.load('package://mass_spring_sim/config/cloth.yaml')
        self.assertTrue(res.success, res.message)
        self.fresh_state(lambda m: list(m.body_names) == ['cloth'])

    def test_load_scene_invalid(self):
        self.assertTrue(self.cut('cloth', [5]).success)
        before = self.fresh_state()
        self.assert_fails(self.load(''), 'empty')
        self.assert_fails(self.load('/nonexistent/scene.yaml'), 'nonexistent')
        self.assert_fails(self.load('package://no_such_package/x.yaml'), 'package')
        # By default only the package's config/ (also the start scene's directory) is allowed:
        # a valid scene elsewhere is refused, naming the path and the directories. Broken files
        # inside an allowed directory: scene_access.test.
        other = os.path.join(PKG, 'test', 'ros', 'scenes', 'hanging_cloth.yaml')
        self.assertEqual(
            self.load(other).message,
            "path: '%s' resolves to '%s', outside the allowed directories [%s] (~scene_dirs)"
            % (other, os.path.realpath(other), os.path.realpath(os.path.join(PKG, 'config'))))
        # The running scene is untouched: same body, the cut node still cut, time goes on.
        after = self.fresh_state(lambda m: m.sim_time > before.sim_time)
        self.assertEqual(list(after.body_names), ['cloth'])
        self.assertFalse(after.alive[5])

    # --- outputs beside the services --------------------------------------------------------
    def test_events_published(self):
        mark = self.events.mark()  # the event may arrive before the service answer does
        self.assertTrue(self.pin('cloth', [33], True, []).success)
        e = self.events.wait_next(5.0, lambda m: m.what == 'pin' and list(m.nodes) == [33],
                                  since=mark)
        self.assertIsNotNone(e, 'no ~events message for an applied pin')
        self.assertEqual(e.body, 'cloth')
        self.assertEqual(e.header.frame_id, 'world')
        self.assert_fails(self.pin('cloth', [999], True, []))
        e = self.events.wait_next(1.0, lambda m: list(m.nodes) == [999])
        self.assertIsNone(e, 'a refused command is not an event')

    def test_diagnostics(self):
        d = self.diag.wait_next(5.0, lambda m: any('simulation' in s.name for s in m.status))
        self.assertIsNotNone(d, 'no diagnostics')
        st = [s for s in d.status if 'simulation' in s.name][0]
        keys = {kv.key: kv.value for kv in st.values}
        for k in ('step rate [Hz]', 'real-time factor (measured)', 'time step [s]',
                  'critical time step [s]', 'time step / critical', 'instability events',
                  'marker detail', 'marker bytes per second', 'state bytes per second'):
            self.assertIn(k, keys)
        # The services scene is small: everything drawn. ~state is published whether or not
        # anyone listens (this test does): its bytes a second are more than zero.
        self.assertTrue(keys['marker detail'].startswith('springs and nodes ('), keys)
        self.assertGreater(float(keys['state bytes per second']), 0.0)
        self.assertLess(float(keys['time step / critical']), 1.0)
        self.assertIn(keys['isa'], ('baseline', 'avx2', 'avx512'))

    def test_tf_frame_per_body(self):
        m = self.tf.wait_next(5.0, lambda m: any(t.child_frame_id == 'cloth' for t in m.transforms))
        self.assertIsNotNone(m, 'no tf for the body')
        t = [t for t in m.transforms if t.child_frame_id == 'cloth'][0]
        self.assertEqual(t.header.frame_id, 'world')
        s = self.fresh_state()
        # Centre of mass of a cloth spanning [0, 1] x [0, 1].
        self.assertTrue(0.0 < t.transform.translation.x < 1.0)
        self.assertTrue(all(math.isfinite(v) for v in (t.transform.translation.x,
                                                       t.transform.translation.y,
                                                       t.transform.translation.z)))
        self.assertEqual(s.header.frame_id, 'world')

    def test_bad_parameters_stop_the_node(self):
        # A different node name each time: private parameters stay on the parameter server.
        for k, (args, word) in enumerate(((['_outer_step:=-1'], 'outer_step'),
                                          (['_scene:=/nonexistent.yaml'], 'nonexistent'),
                                          (['_clock_start:=0.5'], 'clock_start'),
                                          (['_real_time_factor:=-2'], 'real_time_factor'),
                                          (['_scene_dirs:=/no_such_dir_mss'],
                                           "~scene_dirs[0]: '/no_such_dir_mss': No such file"),
                                          (['_scene_dirs:=3'], '~scene_dirs: must be a directory'),
                                          (['_max_nodes:=100'], 'limit 100 nodes'),
                                          (['_isa:=sse9'], "~isa: 'sse9': no such level"),
                                          (['_drag_mode:=screen'],
                                           "~drag_mode: must be paper or offset, got 'screen'"))):
            p = subprocess.run(['rosrun', 'mass_spring_sim', 'mass_spring_node',
                                '__name:=bad_params_node_%d' % k] + args,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=30)
            self.assertNotEqual(p.returncode, 0, args)
            self.assertIn(word, p.stdout.decode(), args)


if __name__ == '__main__':
    rospy.init_node('test_services')
    rostest.rosrun('mass_spring_sim', 'services', ServicesTest)
