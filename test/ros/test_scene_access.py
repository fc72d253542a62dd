#!/usr/bin/python3
"""~load_scene: allowed directories (no escape by '..' or symlink), size limits, exact messages;
every refusal leaves the running scene untouched (scene_access.test sets the parameters)."""
import os
import sys
import unittest

import rospy
import rostest
import rospkg

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402
from mass_spring_sim.srv import LoadScene  # noqa: E402

N = util.NODE
PKG = rospkg.RosPack().get_path('mass_spring_sim')
SCENES = os.path.join(PKG, 'test', 'ros', 'scenes')
CONFIG = os.path.join(PKG, 'config')
# The node's allowed directories, canonical, in the order it names them: ~scene_dirs, then the
# directory of the start scene (hanging_cloth.yaml, 4 x 4 nodes).
ALLOWED = '[%s, %s]' % (os.path.realpath(CONFIG), os.path.realpath(SCENES))
START_NODES = 16


class SceneAccessTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        util.wait_for_service(N + '/load_scene')
        cls.load = rospy.ServiceProxy(N + '/load_scene', LoadScene)
        cls.state = util.state_listener()
        assert cls.state.wait_next(20.0) is not None, 'no ~state'

    def refused(self, path, message):
        """Loading `path` fails with exactly `message`, and the running scene goes on: same
        bodies and nodes, simulated time not turned back to 0 (a load restarts it)."""
        before = self.state.wait_next(5.0)
        self.assertIsNotNone(before)
        res = self.load(path)
        self.assertFalse(res.success)
        self.assertEqual(res.message, message)
        after = self.state.wait_next(5.0, lambda m: m.sim_time > before.sim_time)
        self.assertIsNotNone(after, 'the simulation stopped')
        self.assertEqual(list(after.body_names), list(before.body_names))
        self.assertEqual(len(after.positions), len(before.positions))
        self.assertEqual(after.live_springs, before.live_springs)

    def test_01_start_scene_is_running(self):
        s = self.state.wait_next(5.0)
        self.assertEqual(list(s.body_names), ['cloth'])
        self.assertEqual(len(s.positions), START_NODES)

    def test_outside_every_directory(self):
        path = os.path.join(PKG, 'test', 'fuzz_corpus', 'cloth_small.yaml')
        self.refused(path, "path: '%s' resolves to '%s', outside the allowed directories %s "
                     "(~scene_dirs)" % (path, os.path.realpath(path), ALLOWED))

    def test_dot_dot_cannot_escape(self):
        path = os.path.join(SCENES, '..', '..', 'fuzz_corpus', 'cloth_small.yaml')
        self.refused(path, "path: '%s' resolves to '%s', outside the allowed directories %s "
                     "(~scene_dirs)" % (path, os.path.realpath(path), ALLOWED))

    def test_symlink_cannot_escape(self):
        # test/ros/scenes/link_outside.yaml -> ../../fuzz_corpus/cloth_small.yaml
        path = os.path.join(SCENES, 'link_outside.yaml')
        target = os.path.realpath(os.path.join(PKG, 'test', 'fuzz_corpus', 'cloth_small.yaml'))
        self.assertEqual(os.path.realpath(path), target)
        self.refused(path, "path: '%s' resolves to '%s', outside the allowed directories %s "
                     "(~scene_dirs)" % (path, target, ALLOWED))

    def test_system_file(self):
        self.refused('/etc/passwd', "path: '/etc/passwd' resolves to '/etc/passwd', outside the "
                     "allowed directories %s (~scene_dirs)" % ALLOWED)

    def test_missing_and_special_files(self):
        path = os.path.join(SCENES, 'no_such_scene.yaml')
        self.refused(path, "path: '%s': no such file" % path)
        self.refused(SCENES, "path: '%s': not a regular file" % SCENES)
        self.refused('', 'path: empty')
        self.refused('package://no_such_package_xyz/a.yaml',
                     "path: 'package://no_such_package_xyz/a.yaml': unknown package")

    def test_file_over_max_scene_bytes(self):
        path = os.path.join(SCENES, 'oversized_file.yaml')
        size = os.path.getsize(path)
        self.assertGreater(size, 2048)
        self.refused(path, "path: '%s': %d bytes, limit 2048 bytes (~max_scene_bytes)"
                     % (path, size))

    def test_scene_over_max_nodes(self):
        self.refused(os.path.join(SCENES, 'too_many_nodes.yaml'),
                     'too_many_nodes.yaml:5: bodies[0].rows: scene too large: rows x cols '
                     '40 x 40 = 1600 nodes, limit 1000 nodes in a scene')

    def test_scene_over_max_springs(self):
        self.refused(os.path.join(SCENES, 'too_many_springs.yaml'),
                     'too_many_springs.yaml:6: bodies[0].rows: scene too large: rows x cols '
                     '30 x 30 gives 5102 springs, limit 4000 springs in a scene')

    def test_broken_files_inside(self):
        self.refused(os.path.join(SCENES, 'broken_stiffness.yaml'),
                     'broken_stiffness.yaml:8: bodies[0].stiffness: must be >= 0 N/m, got -5')
        res = self.load(os.path.join(SCENES, 'not_yaml.yaml'))
        self.assertFalse(res.success)
        self.assertIn('not_yaml.yaml', res.message)

    def test_zz_allowed_loads_work(self):
        # Both allowed directories, by package:// and by a path with '..' that stays inside.
        res = self.load('package://mass_spring_sim/config/cube.yaml')
        self.assertTrue(res.success, res.message)
        s = self.state.wait_next(5.0, lambda m: list(m.body_names) == ['cube'])
        self.assertIsNotNone(s)
        self.assertEqual(len(s.positions), 125)
        res = self.load(os.path.join(SCENES, '..', 'scenes', 'hanging_cloth.yaml'))
        self.assertTrue(res.success, res.message)
        s = self.state.wait_next(5.0, lambda m: list(m.body_names) == ['cloth'])
        self.assertEqual(len(s.positions), START_NODES)


if __name__ == '__main__':
    rospy.init_node('test_scene_access')
    rostest.rosrun('mass_spring_sim', 'scene_access', SceneAccessTest)
