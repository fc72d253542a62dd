#!/usr/bin/python3
"""Exact record and replay. A scripted session on a paused node (stepped with ~step): drags by
interactive-marker feedback, a pin, a cut, a grasp following the moving tf frame 'tool', the
obstacle 'probe' following tf, the rope tearing, an integrator switch, a reset (recorded at the
step it was applied, not at the step 0 it leads to). ~events is recorded with rosbag record; a
second node replays the bag (~replay) and must reproduce every recorded state hash and the
final one; while it replays, every service that changes the world is refused. A bag with one drag target changed by 1e-9 m must be reported as
diverged at that event. Then ~save_state, more steps, ~load_state, the same steps: same hash."""
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import rosbag
import rosgraph
import rospy
import rostest
from geometry_msgs.msg import Point
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import InteractiveMarkerFeedback as Feedback

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402
from mass_spring_sim.srv import (Attach, Cut, Detach, Grab, LoadScene,  # noqa: E402
                                 LoadState, NearestNode, Pin, Release, SaveState,
                                 SetIntegrator, Step)

N = util.NODE
EVENTS = N + '/events'
COMMANDS = ('pin', 'unpin', 'grab', 'release', 'cut', 'reset', 'set_integrator',
            'obstacle_pose', 'attach', 'detach', 'instability', 'tear')

pose_at = util.pose_at


def wait_subscribed(topic, node, timeout=30.0):
    master = rosgraph.Master('/test_replay')
    deadline = time.time() + timeout
    while time.time() < deadline:
        _, subs, _ = master.getSystemState()
        if any(t == topic and node in nodes for t, nodes in subs):
            return True
        time.sleep(0.1)
    return False


class ReplayTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        for s in ('step', 'pin', 'cut', 'attach', 'detach', 'set_integrator', 'save_state',
                  'load_state'):
            util.wait_for_service(N + '/' + s)
        cls.step_service = rospy.ServiceProxy(N + '/step', Step)
        cls.pin = rospy.ServiceProxy(N + '/pin', Pin)
        cls.cut = rospy.ServiceProxy(N + '/cut', Cut)
        cls.attach = rospy.ServiceProxy(N + '/attach', Attach)
        cls.detach = rospy.ServiceProxy(N + '/detach', Detach)
        cls.set_integrator = rospy.ServiceProxy(N + '/set_integrator', SetIntegrator)
        cls.reset = rospy.ServiceProxy(N + '/reset', Trigger)
        cls.save = rospy.ServiceProxy(N + '/save_state', SaveState)
        cls.load = rospy.ServiceProxy(N + '/load_state', LoadState)
        cls.pause = rospy.ServiceProxy(N + '/pause', SetBool)
        cls.events = util.EventListener()
        cls.feedback = rospy.Publisher(N + '/interaction/feedback', Feedback, queue_size=50)
        deadline = time.time() + 20.0
        while cls.feedback.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.05)
        assert cls.feedback.get_num_connections() > 0, 'the server does not listen to feedback'
        cls.dir = tempfile.mkdtemp(prefix='mss_replay_')
        cls.scene = rospy.get_param('~scene')

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def step(self, n):
        """~step n outer steps; returns the step event (it carries the state hash after them)."""
        last = self.events.all[-1].header.seq if self.events.all else -1
        r = self.step_service(n)
        self.assertTrue(r.success, r.message)
        e = self.events.wait_for(lambda e: e.what == 'step' and e.header.seq > last, 10.0)
        self.assertIsNotNone(e, 'no step event')
        return e

    def feedback_and_wait(self, event, expect, pose, point=None):
        """Sends one feedback message; waits until its command is on ~events."""
        before = len([e for e in self.events.all if e.what == expect])
        f = util.feedback(event, pose, point)
        self.feedback.publish(f)
        deadline = time.time() + 10.0
        while time.time() < deadline:
            if len([e for e in self.events.all if e.what == expect]) > before:
                return
            time.sleep(0.01)
        self.fail('feedback %d gave no %s event' % (event, expect))

    def session(self):
        self.feedback_and_wait(Feedback.MOUSE_DOWN, 'grab', pose_at(0, 0, 0), Point(0.3, 0.3, 1.0))
        for k in range(1, 4):
            self.step(15)
            self.feedback_and_wait(Feedback.POSE_UPDATE, 'grab', pose_at(0.02 * k, 0.01 * k, 0.05 * k))
        self.step(15)
        self.feedback_and_wait(Feedback.MOUSE_UP, 'release', pose_at(0.06, 0.03, 0.15))
        self.assertTrue(self.pin('cloth', [12], True, [Point(0.0, 0.25, 0.9)]).success)
        self.step(20)
        r = self.attach('cloth', [5, 6], 'tool', 0.0)
        self.assertTrue(r.success, r.message)
        for _ in range(4):
            self.step(10)
            time.sleep(0.1)  # the tool moves meanwhile (tf at 50 Hz)
        self.assertTrue(self.detach('cloth', []).success)
        self.assertTrue(self.cut('cloth', [9]).success)
        self.step(20)
        self.assertTrue(self.set_integrator('velocity_verlet').success)
        self.step(20)
        # A reset (the World's command; the replay runs it as ~reset does), then on from step 0.
        self.assertTrue(self.reset().success)
        self.step(40)

    def check_refusals(self, node):
        """While a replay runs (paused here, before it starts), every service that changes the
        world answers the replay's refusal and changes nothing; the queries are served."""
        refusal = 'replaying a recorded session (~replay): commands are refused until it ends'
        requests = [('pin', Pin, ('cloth', [3], True, [])), ('grab', Grab, ()),
                    ('release', Release, ()), ('cut', Cut, ('cloth', [3])),
                    ('step', Step, (1,)), ('load_scene', LoadScene, (self.scene,)),
                    ('reset', Trigger, ()), ('set_integrator', SetIntegrator, ('rk4',)),
                    ('attach', Attach, ('cloth', [3], 'tool', 0.0)),
                    ('detach', Detach, ('cloth', [])), ('load_state', LoadState, ('x.state',))]
        for name, srv, args in requests:
            r = rospy.ServiceProxy(node + '/' + name, srv)(*args)
            self.assertFalse(r.success, name)
            self.assertEqual(r.message, refusal, name)
        near = rospy.ServiceProxy(node + '/nearest_node', NearestNode)(Point(0.0, 0.0, 1.0))
        self.assertTrue(near.success, near.message)
        self.assertEqual(near.body, 'cloth')

    def replay(self, bag, name, check_refusals=False):
        """Runs a replay node on `bag`; returns (its events, its 'replay' event: how it ended,
        with the step and state hash at the end)."""
        node = '/' + name
        listener = util.EventListener(node)
        proc = subprocess.Popen(
            ['rosrun', 'mass_spring_sim', 'mass_spring_node', '__name:=' + name,
             '_scene:=' + self.scene, '_replay:=' + bag, '_real_time_factor:=0',
             '_markers_rate:=0', '_start_paused:=true'],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            # Started paused: it begins once this listener is connected.
            util.wait_for_service(node + '/pause', 30.0)
            deadline = time.time() + 30.0
            while listener.sub.get_num_connections() == 0 and time.time() < deadline:
                time.sleep(0.05)
            self.assertGreater(listener.sub.get_num_connections(), 0, 'no connection to ' + node)
            if check_refusals:
                self.check_refusals(node)
            self.assertTrue(rospy.ServiceProxy(node + '/pause', SetBool)(False).success)
            done = listener.wait_for(lambda e: e.what == 'replay', 90.0)
        finally:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=20)
        self.assertIsNotNone(done, 'the replay node never said it was done')
        return listener.all, done

    def test_a_recorded_session_replays_bit_for_bit(self):
        bag = os.path.join(self.dir, 'session.bag')
        rec = subprocess.Popen(['rosbag', 'record', '-O', bag, EVENTS, '__name:=event_recorder'],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.assertTrue(wait_subscribed(EVENTS, '/event_recorder'), 'rosbag record not subscribed')
        # Registered is not yet connected: meanwhile tf already moves the probe (on ~events).
        time.sleep(1.0)
        first = self.step(30)  # the rope tears on its own early on
        self.session()
        final = self.step(5)
        time.sleep(0.5)
        self.assertTrue(util.stop_recorder(rec, bag), 'no bag written')
        with rosbag.Bag(bag) as b:
            recorded = [m for _, m, _ in b.read_messages(topics=[EVENTS])]
        kinds = set(e.what for e in recorded)
        for what in ('grab', 'release', 'pin', 'cut', 'attach', 'detach', 'obstacle_pose', 'tear',
                     'set_integrator', 'reset', 'step'):
            self.assertIn(what, kinds, 'no %s event recorded' % what)
        # The bag holds every event from the first of the session to the last, without a gap.
        seqs = [e.header.seq for e in recorded]
        self.assertEqual(seqs, list(range(seqs[0], seqs[0] + len(seqs))))
        self.assertLess(seqs[0], first.header.seq)
        self.assertIn(final.header.seq, seqs)
        self.assertNotEqual(recorded[0].state_hash, final.state_hash)

        events, done = self.replay(bag, 'replay_node', check_refusals=True)
        self.assertTrue(done.detail.startswith('replay done'), done.detail)
        # It ends where the recording ends: after the last event (tf may have moved the probe
        # after the last ~step, at the same step index).
        self.assertEqual(recorded[-1].step, final.step)
        self.assertIn('%d of %d events' % (len(recorded), len(recorded)), done.detail)
        self.assertIn('state hash %x' % recorded[-1].state_hash, done.detail)
        self.assertEqual((done.step, done.state_hash), (final.step, recorded[-1].state_hash))
        # Every command and outcome reproduced in order, with the recorded hash after it.
        want = [(e.step, e.state_hash) for e in recorded if e.what in COMMANDS]
        got = [(e.step, e.state_hash) for e in events
               if e.what in COMMANDS and e.header.seq < done.header.seq]
        self.assertEqual(len(got), len(want))
        self.assertEqual(got, want)

        # One drag target moved by 1e-9 m: the replay reports that event and stops there.
        changed = os.path.join(self.dir, 'changed.bag')
        index = [k for k, e in enumerate(recorded) if e.what == 'grab' and e.targets][1]
        recorded[index].targets[0].x += 1e-9
        with rosbag.Bag(changed, 'w') as b:
            for e in recorded:
                b.write(EVENTS, e, e.header.stamp)
        _, done = self.replay(changed, 'changed_replay')
        self.assertIn("diverged: after event %d 'grab' at step %d the state hash is" %
                      (index, recorded[index].step), done.detail)
        self.assertEqual(done.step, recorded[index].step)

    def test_b_load_state_continues_bit_for_bit(self):
        # tf moves the obstacle 'probe' between two ~step calls (a command like any other): stop
        # the moving frame so that both runs from the saved state see the same commands.
        subprocess.run(['rosnode', 'kill', '/moving_frame'], stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, timeout=30, check=True)
        time.sleep(0.5)
        name = 'mss_test_replay_%d.state' % os.getpid()
        saved = self.save(name)
        self.assertTrue(saved.success, saved.message)
        try:
            after = self.step(40)
            self.assertNotEqual(after.state_hash, saved.state_hash)
            loaded = self.load(name)
            self.assertTrue(loaded.success, loaded.message)
            self.assertEqual((loaded.step, loaded.state_hash), (saved.step, saved.state_hash))
            again = self.step(40)
            self.assertEqual((again.step, again.state_hash), (after.step, after.state_hash))
        finally:
            path = os.path.join(os.environ.get('ROS_HOME', os.path.expanduser('~/.ros')), name)
            if os.path.exists(path):
                os.remove(path)
        # Outside ~state_dir, or missing: refused, naming the path; nothing changes.
        outside = 'outside the allowed directories [%s] (~state_dir)' % os.path.realpath(
            os.environ.get('ROS_HOME', os.path.expanduser('~/.ros')))
        for bad, needle in (('/etc/hostname', "resolves to '/etc/hostname', " + outside),
                            ('../' + name, outside),
                            ('no_such.state', "no_such.state': no such file")):
            r = self.load(bad)
            self.assertFalse(r.success, bad)
            self.assertIn(needle, r.message)
            self.assertEqual(r.state_hash, again.state_hash)


if __name__ == '__main__':
    rospy.init_node('test_replay')
    rostest.rosrun('mass_spring_sim', 'replay', ReplayTest)
