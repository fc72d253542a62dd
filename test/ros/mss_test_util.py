"""Helpers shared by the rostest scripts of mass_spring_sim (no test cases here)."""
import math
import os
import signal
import threading
import time

import rospy
from mass_spring_sim.msg import Event, State
from geometry_msgs.msg import Pose
from visualization_msgs.msg import InteractiveMarkerFeedback, MarkerArray

NODE = '/mass_spring_node'


def pose_at(x, y, z):
    """A pose at (x, y, z) m with the identity orientation."""
    p = Pose()
    p.position.x, p.position.y, p.position.z = x, y, z
    p.orientation.w = 1.0
    return p


def feedback(event, pose=None, point=None, entry=0, marker='cloth', frame='world',
             client='/rviz/InteractiveMarkers'):
    """An interactive-marker feedback message as rviz sends it for the drag control of
    `marker`; `point` (the mouse's 3-D point) is set valid when given."""
    f = InteractiveMarkerFeedback()
    f.header.frame_id = frame
    f.client_id = client
    f.marker_name = marker
    f.control_name = 'drag'
    f.event_type = event
    f.pose = pose if pose is not None else pose_at(0.0, 0.0, 0.0)
    f.menu_entry_id = entry
    if point is not None:
        f.mouse_point = point
        f.mouse_point_valid = True
    return f


class Latest(object):
    """Keeps the latest message of a topic, and a count."""

    def __init__(self, topic, msg_type):
        self._lock = threading.Lock()
        self._msg = None
        self.count = 0
        self.sub = rospy.Subscriber(topic, msg_type, self._cb, queue_size=5)

    def _cb(self, msg):
        with self._lock:
            self._msg = msg
            self.count += 1

    def get(self):
        with self._lock:
            return self._msg

    def mark(self):
        """A position in the stream, for wait_next(since=...)."""
        with self._lock:
            return self.count

    def wait_next(self, timeout=10.0, pred=None, since=None):
        """A message received after this call, or after mark() `since` (and satisfying pred),
        or None on timeout. Only the latest message is kept: pred sees the newest one."""
        with self._lock:
            start = self.count if since is None else since
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            with self._lock:
                msg, count = self._msg, self.count
            if count > start and (pred is None or pred(msg)):
                return msg
            time.sleep(0.01)
        return None


def state_listener(node=NODE):
    return Latest(node + '/state', State)


def markers_listener():
    return Latest(NODE + '/markers', MarkerArray)


def finite_point(p):
    return math.isfinite(p.x) and math.isfinite(p.y) and math.isfinite(p.z)


def body_slice(state, name):
    b = list(state.body_names).index(name)
    first = state.body_first_node[b]
    return first, first + state.body_node_count[b]


def markers_by_ns(array):
    return {m.ns: m for m in array.markers}


def stop_recorder(proc, bag, timeout=20.0):
    """Stops `rosbag record` (started with subprocess.Popen) and waits until its bag is closed.
    The rosbag script passes SIGINT on to its recorder and exits at once, before the recorder
    has closed the bag (renamed BAG.active to BAG): waiting for the script alone is a race.
    Returns True when the bag is there."""
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=timeout)
    deadline = time.time() + timeout
    while time.time() < deadline:
        if os.path.exists(bag) and not os.path.exists(bag + '.active'):
            return True
        time.sleep(0.05)
    return os.path.exists(bag)


def wait_for_service(name, timeout=20.0):
    rospy.wait_for_service(name, timeout=timeout)


class Collector(object):
    """Every message of a topic since the subscription (those `keep` accepts, if given);
    wait_for() returns the first that matches."""

    def __init__(self, topic, msg_type, keep=None, queue_size=100):
        self._lock = threading.Lock()
        self._keep = keep
        self.all = []
        self.sub = rospy.Subscriber(topic, msg_type, self._cb, queue_size=queue_size)

    def _cb(self, msg):
        if self._keep is not None and not self._keep(msg):
            return
        with self._lock:
            self.all.append(msg)

    def wait_for(self, pred, timeout):
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            with self._lock:
                found = [e for e in self.all if pred(e)]
            if found:
                return found[0]
            time.sleep(0.02)
        return None


class EventListener(Collector):
    """Every ~events message since the subscription."""

    def __init__(self, node=NODE):
        super(EventListener, self).__init__(node + '/events', Event, queue_size=1000)
