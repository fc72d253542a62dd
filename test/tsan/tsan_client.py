#!/usr/bin/python3
"""Load for the ThreadSanitizer scenario (scripts/tsan.sh): keeps every thread of the running
mass_spring_node busy at once for DURATION seconds, then checks the node still answers.

    tsan_client.py DURATION SUMMARY.json SCENE...

At the same time, each from its own client thread:
  - service calls in a shuffled cycle: nearest_node, pin/unpin (with positions), grab/release,
    pause + step + unpause, set_integrator (fast path, general path, back), cut, reset, save_state /
    load_state, attach / detach to a moving tf frame, load_scene (the SCENEs in turn: a new World, its step
    threads and new interactive markers while feedback is arriving);
  - interactive-marker feedback as rviz sends it: drags of the body (MOUSE_DOWN, POSE_UPDATEs,
    MOUSE_UP), right-click menu entries, drags of pin handles, and feedback for unknown markers;
  - dynamic_reconfigure updates of ~tuning and ~tuning/cloth;
  - a tf frame moving at 50 Hz (the node's tf listener thread fills its buffer);
  - subscribers to ~state, ~markers, ~events, /diagnostics and the interaction topics, so that
    roscpp's threads have every publication to send.
Refusals are fine (a node index cut away, a state of another scene): an answer is what counts.
The summary has the calls answered per service, the feedback sent and the messages received.
Exit status 1 if a service never answered or never succeeded, a scene never loaded, /diagnostics
never showed both step paths (grid fast path and general) on two threads, or the node stopped
answering.
"""
import json
import os
import random
import sys
import threading
import time

import rospy
import tf2_ros
from dynamic_reconfigure.msg import Config, DoubleParameter, StrParameter
from dynamic_reconfigure.srv import Reconfigure
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point, TransformStamped
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import InteractiveMarkerFeedback as Feedback
from visualization_msgs.msg import InteractiveMarkerUpdate, MarkerArray

from mass_spring_sim.msg import Event, State
from mass_spring_sim.srv import (Attach, Cut, Detach, Grab, LoadScene, LoadState, NearestNode,
                                 Pin, Release, SaveState, SetIntegrator, Step)

# The message builders the rostests use (test/ros/mss_test_util.py).
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'ros'))
from mss_test_util import feedback, pose_at  # noqa: E402

N = '/mass_spring_node'
NODES = 144  # tsan_cloth.yaml: 12 x 12
PIN_HERE, UNPIN, CUT_HERE, RELEASE = 1, 2, 3, 4  # the node's menu entries, in insertion order
FRAME = 'tsan_tool'


class Counts(object):
    def __init__(self):
        self._lock = threading.Lock()
        self.values = {}

    def add(self, key, n=1):
        with self._lock:
            self.values[key] = self.values.get(key, 0) + n


def random_point(rng, spread=0.3):
    return Point(rng.uniform(-spread, spread), rng.uniform(-spread, spread),
                 1.0 + rng.uniform(-spread, spread))


class Load(object):
    def __init__(self, duration, scenes):
        self.deadline = time.time() + duration
        self.scenes = scenes
        self.loads = 0
        self.answered = Counts()
        self.succeeded = Counts()  # answers with success true (or no success field)
        self.errors = Counts()
        self.step_paths = Counts()  # /diagnostics: 'step path' x 'threads' seen
        self.sent = Counts()
        self.received = Counts()
        names = {'nearest_node': NearestNode, 'pin': Pin, 'grab': Grab, 'release': Release,
                 'step': Step, 'pause': SetBool, 'set_integrator': SetIntegrator, 'cut': Cut,
                 'reset': Trigger, 'save_state': SaveState, 'load_state': LoadState,
                 'attach': Attach, 'detach': Detach, 'load_scene': LoadScene}
        for name in names:
            rospy.wait_for_service(N + '/' + name, timeout=120.0)
        self.srv = {name: rospy.ServiceProxy(N + '/' + name, t) for name, t in names.items()}
        self.feedback_pub = rospy.Publisher(N + '/interaction/feedback', Feedback, queue_size=100)
        self.subs = [
            rospy.Subscriber(N + '/state', State, lambda m: self.received.add('state')),
            rospy.Subscriber(N + '/markers', MarkerArray, lambda m: self.received.add('markers')),
            rospy.Subscriber(N + '/events', Event, lambda m: self.received.add('events')),
            rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics),
            rospy.Subscriber(N + '/interaction/update', InteractiveMarkerUpdate,
                             lambda m: self.received.add('interaction_update')),
        ]

    def on_diagnostics(self, msg):
        self.received.add('diagnostics')
        for status in msg.status:
            kv = {v.key: v.value for v in status.values}
            if 'step path' in kv:
                self.step_paths.add('%s, %s threads' % (kv['step path'], kv.get('threads', '?')))

    def running(self):
        return time.time() < self.deadline and not rospy.is_shutdown()

    def call(self, name, *args):
        try:
            res = self.srv[name](*args)
            self.answered.add(name)
            if getattr(res, 'success', True):
                self.succeeded.add(name)
            return res
        except (rospy.ServiceException, rospy.ROSException) as exc:
            self.errors.add(name)
            rospy.logwarn('%s: %s', name, exc)
            return None

    # --- service calls ---------------------------------------------------------------------------
    def services(self, seed):
        rng = random.Random(seed)
        actions = [self.nearest_and_pin, self.grab_release, self.paused_steps, self.integrators,
                   self.cut, self.reset, self.save_load, self.attach_detach, self.load_scene]
        while self.running():
            rng.shuffle(actions)
            for action in actions:
                if not self.running():
                    break
                action(rng)

    def nearest_and_pin(self, rng):
        res = self.call('nearest_node', random_point(rng))
        node = res.node if res is not None and res.success else rng.randrange(NODES)
        self.call('pin', 'cloth', [node], True, [random_point(rng)])
        self.call('pin', 'cloth', [node], False, [])

    def grab_release(self, rng):
        node = rng.randrange(NODES)
        for _ in range(3):
            self.call('grab', 'cloth', node, random_point(rng))
        self.call('release', 'cloth', node)

    def paused_steps(self, rng):
        self.call('pause', True)
        self.call('step', rng.randint(1, 3))
        self.call('pause', False)

    def integrators(self, rng):
        for name in ('symplectic_euler', 'velocity_verlet', 'central_difference'):
            self.call('set_integrator', name)

    def cut(self, rng):
        self.call('cut', 'cloth', [rng.randrange(12, NODES)])

    def reset(self, rng):
        self.call('reset')

    def save_load(self, rng):
        self.call('save_state', 'tsan.state')
        self.call('load_state', 'tsan.state')

    def attach_detach(self, rng):
        self.call('attach', 'cloth', [rng.randrange(NODES)], FRAME, 0.0)
        time.sleep(0.05)
        self.call('detach', 'cloth', [])

    def load_scene(self, rng):
        # Both service threads come here; an exact alternation does not matter.
        self.loads += 1
        scene = self.scenes[self.loads % len(self.scenes)]
        res = self.call('load_scene', scene)
        if res is not None and res.success:
            self.succeeded.add('load_scene ' + scene.rsplit('/', 1)[-1])

    # --- interactive-marker feedback -------------------------------------------------------------
    def send(self, event, marker='cloth', pose=None, point=None, entry=0):
        f = feedback(event, pose=pose, point=point, entry=entry, marker=marker)
        f.header.stamp = rospy.Time.now()
        self.feedback_pub.publish(f)
        self.sent.add('feedback')

    def feedback_loop(self, seed):
        rng = random.Random(seed)
        rate = rospy.Rate(200)
        while self.running():
            kind = rng.random()
            if kind < 0.5:  # a drag of the body
                self.send(Feedback.MOUSE_DOWN, point=random_point(rng))
                for k in range(1, 6):
                    self.send(Feedback.POSE_UPDATE, pose=pose_at(0.0, 0.01 * k, 0.02 * k))
                    rate.sleep()
                self.send(Feedback.MOUSE_UP, pose=pose_at(0.0, 0.05, 0.1))
            elif kind < 0.8:  # the right-click menu
                entry = rng.choice([PIN_HERE, UNPIN, CUT_HERE, RELEASE])
                if entry == CUT_HERE and rng.random() < 0.7:
                    entry = PIN_HERE  # cut rarely: the cloth should not fall apart at once
                self.send(Feedback.MENU_SELECT, point=random_point(rng), entry=entry)
            elif kind < 0.95:  # a drag of a pin handle (corner 0 is pinned in the scene)
                p = pose_at(-0.2, -0.2, 1.0)
                self.send(Feedback.MOUSE_DOWN, marker='cloth/pin/0', pose=p)
                self.send(Feedback.POSE_UPDATE, marker='cloth/pin/0', pose=pose_at(-0.2, -0.2, 1.05))
                self.send(Feedback.MOUSE_UP, marker='cloth/pin/0', pose=pose_at(-0.2, -0.2, 1.05))
            else:  # a marker that does not exist
                self.send(Feedback.MOUSE_DOWN, marker='nobody', point=random_point(rng))
            rate.sleep()

    # --- dynamic_reconfigure ---------------------------------------------------------------------
    def tuning_loop(self, seed):
        rng = random.Random(seed)
        rospy.wait_for_service(N + '/tuning/set_parameters', timeout=60.0)
        rospy.wait_for_service(N + '/tuning/cloth/set_parameters', timeout=60.0)
        glob = rospy.ServiceProxy(N + '/tuning/set_parameters', Reconfigure)
        body = rospy.ServiceProxy(N + '/tuning/cloth/set_parameters', Reconfigure)
        while self.running():
            try:
                c = Config()
                c.doubles = [DoubleParameter('environment_damping', rng.uniform(0.1, 1.0)),
                             DoubleParameter('safety_factor', rng.uniform(0.5, 0.9))]
                if rng.random() < 0.2:
                    c.strs = [StrParameter('integrator', rng.choice(
                        ['central_difference', 'symplectic_euler']))]
                glob(c)
                self.answered.add('tuning')
                c = Config()
                c.doubles = [DoubleParameter('stiffness_scale', rng.uniform(0.5, 2.0)),
                             DoubleParameter('damping_scale', rng.uniform(0.5, 2.0))]
                body(c)
                self.answered.add('tuning/cloth')
            except (rospy.ServiceException, rospy.ROSException) as exc:
                # Both scenes have the body cloth, whose server stays through a load; a
                # failure here is still only counted (the node must answer, not this call).
                self.errors.add('tuning')
                rospy.logdebug('tuning: %s', exc)
                time.sleep(0.05)
            time.sleep(0.02)

    # --- a moving tf frame -----------------------------------------------------------------------
    def tf_loop(self):
        broadcaster = tf2_ros.TransformBroadcaster()
        rate = rospy.Rate(50)
        t0 = time.time()
        while self.running():
            t = TransformStamped()
            t.header.stamp = rospy.Time.now()
            t.header.frame_id = 'world'
            t.child_frame_id = FRAME
            t.transform.translation.x = 0.1 * ((time.time() - t0) % 1.0)
            t.transform.translation.z = 1.0
            t.transform.rotation.w = 1.0
            broadcaster.sendTransform(t)
            self.sent.add('tf')
            rate.sleep()


def main():
    duration = float(sys.argv[1])
    summary_file = sys.argv[2]
    scenes = sys.argv[3:]
    rospy.init_node('tsan_client', disable_signals=True)
    load = Load(duration, scenes)
    threads = [threading.Thread(target=load.services, args=(1,)),
               threading.Thread(target=load.services, args=(2,)),
               threading.Thread(target=load.feedback_loop, args=(3,)),
               threading.Thread(target=load.tuning_loop, args=(4,)),
               threading.Thread(target=load.tf_loop)]
    for t in threads:
        t.daemon = True
        t.start()
    for t in threads:
        t.join(duration + 60.0)
    # Still answering after the load?
    load.call('reset')
    alive = load.call('nearest_node', Point(0.0, 0.0, 1.0)) is not None
    missing = [name for name in load.srv if load.answered.values.get(name, 0) == 0]
    # What the run must have exercised, or it proves little: every service succeeded at least
    # once, each scene was loaded, and both step paths ran on two threads.
    wanted = (list(load.srv) + ['load_scene ' + s.rsplit('/', 1)[-1] for s in scenes])
    never_succeeded = [name for name in wanted if load.succeeded.values.get(name, 0) == 0]
    paths = ['grid fast path, 2 threads', 'general, 2 threads']
    paths_missing = [p for p in paths if load.step_paths.values.get(p, 0) == 0]
    summary = {'answered': load.answered.values, 'succeeded': load.succeeded.values,
               'errors': load.errors.values, 'sent': load.sent.values,
               'received': load.received.values, 'step_paths': load.step_paths.values,
               'never_answered': missing, 'never_succeeded': never_succeeded,
               'step_paths_missing': paths_missing, 'alive_after': alive}
    with open(summary_file, 'w') as f:
        json.dump(summary, f, indent=1, sort_keys=True)
    print(json.dumps(summary, sort_keys=True))
    return 0 if alive and not missing and not never_succeeded and not paths_missing else 1


if __name__ == '__main__':
    sys.exit(main())
