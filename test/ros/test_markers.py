#!/usr/bin/python3
"""~markers: contents and counts match the live nodes and springs, frame ids, no NaN, surfaces;
a cut removes exactly the touching springs; a pinned cloth hangs and holds."""
import math
import os
import sys
import unittest

import rospy
import rostest
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import Marker

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402
from mass_spring_sim.srv import Cut, Grab, LoadScene, Pin  # noqa: E402
from geometry_msgs.msg import Point  # noqa: E402

N = util.NODE


def same(p, q):
    return p.x == q.x and p.y == q.y and p.z == q.z


class MarkersTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        for s in ('cut', 'pin', 'grab', 'reset', 'pause'):
            util.wait_for_service(N + '/' + s)
        cls.cut = rospy.ServiceProxy(N + '/cut', Cut)
        cls.pin = rospy.ServiceProxy(N + '/pin', Pin)
        cls.grab = rospy.ServiceProxy(N + '/grab', Grab)
        cls.reset = rospy.ServiceProxy(N + '/reset', Trigger)
        cls.pause = rospy.ServiceProxy(N + '/pause', SetBool)
        cls.load = rospy.ServiceProxy(N + '/load_scene', LoadScene)
        cls.state = util.state_listener()
        cls.markers = util.markers_listener()
        assert cls.state.wait_next(20.0) is not None
        assert cls.markers.wait_next(20.0) is not None

    def setUp(self):
        self.pause(True)
        self.reset()

    def snapshot(self):
        """A state and a marker array built after it, both while paused (same positions)."""
        s = self.state.wait_next(5.0, lambda m: m.paused)
        self.assertIsNotNone(s)
        self.markers.wait_next(5.0)  # one that may predate the state
        m = self.markers.wait_next(5.0)
        self.assertIsNotNone(m)
        return s, util.markers_by_ns(m), m

    def test_contents_match_state(self):
        s, ns, array = self.snapshot()
        for key in ('cloth/springs', 'cloth/surface', 'cloth/nodes', 'cloth/pinned'):
            self.assertIn(key, ns)
            self.assertEqual(ns[key].action, Marker.ADD, key)
        self.assertEqual(ns['cloth/springs'].type, Marker.LINE_LIST)
        self.assertEqual(ns['cloth/surface'].type, Marker.TRIANGLE_LIST)
        self.assertEqual(ns['cloth/nodes'].type, Marker.SPHERE_LIST)
        self.assertEqual(ns['cloth/pinned'].type, Marker.SPHERE_LIST)
        self.assertEqual(len(ns['cloth/springs'].points), 2 * s.live_springs)
        self.assertEqual(len(ns['cloth/springs'].colors), len(ns['cloth/springs'].points))
        self.assertEqual(len(ns['cloth/nodes'].points), s.live_nodes)
        self.assertEqual(len(ns['cloth/pinned'].points), sum(s.pinned))
        self.assertEqual(len(ns['cloth/surface'].points), 3 * 19 * 19 * 2)
        for m in array.markers:
            if m.action == Marker.DELETEALL:
                continue
            self.assertEqual(m.header.frame_id, 'world', m.ns)
            self.assertEqual(m.id, 0, m.ns)
            for p in m.points:
                self.assertTrue(util.finite_point(p), m.ns)
            for v in (m.scale.x, m.scale.y, m.scale.z, m.pose.orientation.w):
                self.assertTrue(math.isfinite(v))
            self.assertEqual(m.pose.orientation.w, 1.0)

    def test_cut_removes_exactly_touching_springs(self):
        s, ns, _ = self.snapshot()
        node = 150
        p = s.positions[node]
        lines = ns['cloth/springs'].points
        touching = sum(1 for k in range(0, len(lines), 2)
                       if same(lines[k], p) or same(lines[k + 1], p))
        tris = ns['cloth/surface'].points
        touching_tris = sum(1 for k in range(0, len(tris), 3)
                            if any(same(tris[k + d], p) for d in range(3)))
        self.assertGreater(touching, 0)
        res = self.cut('cloth', [node])
        self.assertTrue(res.success, res.message)
        self.assertEqual(res.springs_removed, touching)
        s2 = self.state.wait_next(5.0, lambda m: not m.alive[node])
        self.assertIsNotNone(s2)
        m2 = util.markers_by_ns(self.markers.wait_next(5.0, lambda a: len(
            util.markers_by_ns(a)['cloth/nodes'].points) == s.live_nodes - 1))
        lines2 = m2['cloth/springs'].points
        self.assertEqual(len(lines2), len(lines) - 2 * touching)
        self.assertFalse(any(same(q, p) for q in lines2), 'a spring still touches the cut node')
        self.assertEqual(len(m2['cloth/surface'].points), len(tris) - 3 * touching_tris)
        self.assertFalse(any(same(q, p) for q in m2['cloth/nodes'].points))

    def test_grabbed_highlighted_and_empty_lists_deleted(self):
        s, ns, _ = self.snapshot()
        self.assertNotIn('cloth/grabbed', [k for k, m in ns.items() if m.action == Marker.ADD])
        self.assertTrue(self.grab('cloth', 399, Point(1.0, 1.0, 1.0)).success)
        m = self.markers.wait_next(5.0, lambda a: util.markers_by_ns(a)['cloth/grabbed'].action
                                   == Marker.ADD)
        self.assertIsNotNone(m, 'grabbed node not highlighted')
        self.assertEqual(len(util.markers_by_ns(m)['cloth/grabbed'].points), 1)
        pinned = [i for i, v in enumerate(s.pinned) if v]
        self.assertTrue(self.pin('cloth', pinned, False, []).success)
        m = self.markers.wait_next(5.0, lambda a: util.markers_by_ns(a)['cloth/pinned'].action
                                   == Marker.DELETE)
        self.assertIsNotNone(m, 'an empty pinned list must be deleted')

    def test_pinned_cloth_hangs_and_holds(self):
        s0, _, _ = self.snapshot()
        pinned = [i for i, v in enumerate(s0.pinned) if v]
        self.assertEqual(pinned, [0, 19])
        self.pause(False)
        s = self.state.wait_next(30.0, lambda m: m.sim_time > 3.0)
        self.assertIsNotNone(s, 'simulation does not advance')
        for i in pinned:  # holds: the pins do not move
            self.assertAlmostEqual(s.positions[i].x, s0.positions[i].x, places=12)
            self.assertAlmostEqual(s.positions[i].y, s0.positions[i].y, places=12)
            self.assertAlmostEqual(s.positions[i].z, s0.positions[i].z, places=12)
        zs = [p.z for p in s.positions]
        self.assertLess(min(zs), 1.0 - 0.3, 'the cloth must hang below its pins')
        self.assertGreater(min(zs), 1.0 - 2.0, 'the cloth must not fall away')
        self.assertTrue(all(util.finite_point(p) for p in s.positions))
        self.assertEqual(s.instability_events, 0)
        m = util.markers_by_ns(self.markers.wait_next(5.0))
        self.assertTrue(all(util.finite_point(p) for p in m['cloth/springs'].points))

    def test_cube_surface_and_scene_switch(self):
        self.assertTrue(self.load('package://mass_spring_sim/config/cube.yaml').success)
        try:
            a = self.markers.wait_next(5.0, lambda a: 'cube/nodes' in util.markers_by_ns(a))
            self.assertIsNotNone(a)
            ns = util.markers_by_ns(a)
            self.assertNotIn('cloth/nodes', ns, 'markers of the old scene must go')
            s = self.state.wait_next(5.0, lambda m: list(m.body_names) == ['cube'])
            self.assertEqual(len(ns['cube/nodes'].points), s.live_nodes)
            self.assertEqual(len(ns['cube/springs'].points), 2 * s.live_springs)
            # 4 x 4 cells per face, 2 triangles per cell, 6 faces.
            self.assertEqual(len(ns['cube/surface'].points), 3 * 4 * 4 * 2 * 6)
            self.assertEqual(ns['cube/pinned'].action, Marker.DELETE)
        finally:
            self.assertTrue(self.load('package://mass_spring_sim/config/cloth.yaml').success)
        self.state.wait_next(5.0, lambda m: list(m.body_names) == ['cloth'])


    def test_mesh_scene_surface(self):
        """The demo's tetrahedral block: its markers draw the boundary faces of the tetrahedra."""
        self.assertTrue(self.load('package://mass_spring_sim/config/tissue_block.yaml').success)
        try:
            a = self.markers.wait_next(5.0, lambda a: 'tissue/nodes' in util.markers_by_ns(a))
            self.assertIsNotNone(a)
            ns = util.markers_by_ns(a)
            s = self.state.wait_next(5.0, lambda m: list(m.body_names) == ['tissue'])
            self.assertIsNotNone(s)
            # 7 x 5 x 3 nodes; 432 tetrahedron edges (244 along the grid, one diagonal on each of
            # the 188 cell faces); 88 squares on the block's faces, two triangles each.
            self.assertEqual(s.live_nodes, 105)
            self.assertEqual(s.live_springs, 432)
            self.assertEqual(len(ns['tissue/nodes'].points), 105)
            self.assertEqual(len(ns['tissue/springs'].points), 2 * 432)
            self.assertEqual(ns['tissue/surface'].type, Marker.TRIANGLE_LIST)
            self.assertEqual(len(ns['tissue/surface'].points), 3 * 176)
            self.assertEqual(len(ns['tissue/pinned'].points), 35)
            self.assertTrue(all(util.finite_point(p) for p in ns['tissue/surface'].points))
        finally:
            self.assertTrue(self.load('package://mass_spring_sim/config/cloth.yaml').success)
        self.state.wait_next(5.0, lambda m: list(m.body_names) == ['cloth'])


if __name__ == '__main__':
    rospy.init_node('test_markers')
    rostest.rosrun('mass_spring_sim', 'markers', MarkersTest)
