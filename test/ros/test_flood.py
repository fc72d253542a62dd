#!/usr/bin/python3
"""Flood of interactive-marker feedback: ~rate messages per second (1 000) for ~duration seconds
(30): drags of the free corner (MOUSE_DOWN, a stream of POSE_UPDATEs, MOUSE_UP), a pin and unpin
from the menu now and then, and 5 % malformed messages (NaN poses) among them. Meanwhile the node
must keep its real-time factor at 0.95 or more — simulated time over wall time across the flood,
from ~state — with no one-second window (the factor the node reports on ~state) below 0.8, and
its resident memory (VmRSS in /proc/<pid>/status) must grow by at most 5 MB. Prints the figures
for docs/reliability.md.

A one-second window below 0.8 is the flood's fault unless the machine itself stalled then: a
canary thread in this process wakes every 5 ms and records every gap of 0.1 s or more. On two
cores the node's stepping thread can take one core at most, so a gap here means that the whole
machine (or this virtual machine's host) stopped running us, not that the node was busy; such a
window is counted, printed and excused. (The project's CI failed this test once, on a run whose
log kept no reason; elsewhere, even with compile jobs beside it, the lowest window read 0.87.)
The factor over the whole flood must hold 0.95 regardless."""
import math
import os
import sys
import threading
import time
import unittest
import xmlrpc.client

import rosgraph
import rosnode
import rospy
import rostest
from visualization_msgs.msg import InteractiveMarkerFeedback as Feedback

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402
from mass_spring_sim.msg import State  # noqa: E402

N = util.NODE
CORNER = 399            # the free corner of the default 20 x 20 cloth
PIN_HERE, UNPIN = 1, 2  # menu entry ids, in insertion order
MIN_RTF = 0.95          # over the whole flood
MIN_WINDOW_RTF = 0.8    # any one second of it (a stall)
MAX_GROWTH_KB = 5 * 1024
STALL_S = 0.1           # a gap in the canary's 5 ms wake-ups that counts as a machine stall
NODE_WINDOW_S = 2.5     # a state reports the node's last window of >= 1 s, measured <= 1 s ago


class StallCanary(threading.Thread):
    """Sleeps 5 ms at a time and records (start, end) of every wake-up gap >= STALL_S."""

    def __init__(self):
        super().__init__(daemon=True)
        self.gaps = []
        self.running = True

    def run(self):
        last = time.time()
        while self.running:
            time.sleep(0.005)
            now = time.time()
            if now - last >= STALL_S:
                self.gaps.append((last, now))
            last = now

    def stalled_within(self, t0, t1):
        return [g for g in self.gaps if g[1] >= t0 and g[0] <= t1]


def node_pid(name):
    master = rosgraph.Master('/test_flood')
    uri = rosnode.get_api_uri(master, name)
    code, _, pid = xmlrpc.client.ServerProxy(uri).getPid('/test_flood')
    assert code == 1, 'getPid failed'
    return pid


def rss_kb(pid):
    with open('/proc/%d/status' % pid) as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    raise AssertionError('no VmRSS for pid %d' % pid)

pose_at = util.pose_at


class FloodTest(unittest.TestCase):
    def setUp(self):
        self.duration = float(rospy.get_param('~duration', 30.0))
        self.rate = float(rospy.get_param('~rate', 1000.0))
        self.lock = threading.Lock()
        self.samples = []  # (wall time, real_time_factor, any grabbed, pinned corner)
        self.state_sub = rospy.Subscriber(N + '/state', State, self.on_state, queue_size=10)
        self.pub = rospy.Publisher(N + '/interaction/feedback', Feedback, queue_size=1000)
        deadline = time.time() + 20.0
        while self.pub.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.05)
        self.assertGreater(self.pub.get_num_connections(), 0, 'nobody listens to feedback')
        self.pid = node_pid(N)

    def on_state(self, s):
        with self.lock:
            self.samples.append((time.time(), s.real_time_factor, any(s.grabbed),
                                 s.pinned[CORNER] if len(s.pinned) > CORNER else False,
                                 s.positions[CORNER] if len(s.positions) > CORNER else None,
                                 s.sim_time))

    def window(self, t0, t1):
        with self.lock:
            return [x for x in self.samples if t0 <= x[0] <= t1]

    @staticmethod
    def feedback(event, pose, point=None, entry=0):
        return util.feedback(event, pose, point, entry, client='/flood')

    def messages(self):
        """An endless, cyclic stream: every 1 000 messages one drag of the corner (a press at
        it, 997 pose updates tracing a circle of 5 cm, a release) and a pin / unpin from the
        menu; every 20th pose update has a NaN pose (refused)."""
        k = 0
        while True:
            with self.lock:
                corner = self.samples[-1][4]
            yield self.feedback(Feedback.MOUSE_DOWN, pose_at(0, 0, 0), point=corner)
            for j in range(997):
                a = 2.0 * math.pi * j / 997.0
                if j % 20 == 19:
                    yield self.feedback(Feedback.POSE_UPDATE, pose_at(float('nan'), 0, 0))
                else:
                    yield self.feedback(Feedback.POSE_UPDATE,
                                        pose_at(0.05 * math.sin(a), 0.0, 0.05 * (1 - math.cos(a))))
            yield self.feedback(Feedback.MOUSE_UP, pose_at(0, 0, 0))
            yield self.feedback(Feedback.MENU_SELECT, pose_at(0, 0, 0), point=corner,
                                entry=PIN_HERE if k % 2 == 0 else UNPIN)
            k += 1

    def test_flood(self):
        self.assertIsNotNone(util.state_listener().wait_next(20.0), 'no ~state')
        time.sleep(3.0)  # the node's real-time factor is measured over the last second
        quiet = [x[1] for x in self.window(time.time() - 2.0, time.time())]
        rss_before = rss_kb(self.pid)

        canary = StallCanary()
        canary.start()
        stream = self.messages()
        sent = 0
        batch = 10
        period = batch / self.rate
        t0 = time.time()
        next_t = t0
        rss_curve = [(0.0, rss_before)]
        while time.time() - t0 < self.duration:
            for _ in range(batch):
                self.pub.publish(next(stream))
            sent += batch
            next_t += period
            delay = next_t - time.time()
            if delay > 0:
                time.sleep(delay)
            if sent % 5000 == 0:
                rss_curve.append((time.time() - t0, rss_kb(self.pid)))
        t1 = time.time()
        rss_after = rss_kb(self.pid)
        time.sleep(1.5)  # the window that covers the end of the flood
        canary.running = False
        flood = self.window(t0 + 1.5, t1 + 1.0)
        rtf = [x[1] for x in flood]
        # One-second windows below MIN_WINDOW_RTF: excused where the machine stalled meanwhile.
        low = [x for x in flood if x[1] < MIN_WINDOW_RTF]
        unexplained = [x for x in low if not canary.stalled_within(x[0] - NODE_WINDOW_S, x[0])]
        longest = max((g[1] - g[0] for g in canary.gaps), default=0.0)
        overall = (flood[-1][5] - flood[0][5]) / (flood[-1][0] - flood[0][0])
        achieved = sent / (t1 - t0)
        growth = rss_after - rss_before
        print('[flood] %d feedback messages in %.1f s (%.0f/s); real-time factor during the '
              'flood: %.3f (simulated / wall time); one-second windows: min %.3f, mean %.3f over '
              '%d states (quiet before: min %.3f); VmRSS %d kB before, %d kB after (%+d kB); '
              'VmRSS curve [s, kB]: %s; machine stalls seen by the test: %d (longest %.0f ms), '
              'states with a window below %.2f: %d, unexplained by a stall: %d'
              % (sent, t1 - t0, achieved, overall, min(rtf), sum(rtf) / len(rtf), len(rtf),
                 min(quiet) if quiet else float('nan'), rss_before, rss_after, growth,
                 ' '.join('%.0f:%d' % c for c in rss_curve), len(canary.gaps), 1000 * longest,
                 MIN_WINDOW_RTF, len(low), len(unexplained)))
        sys.stdout.flush()
        self.assertGreater(achieved, 0.95 * self.rate,
                           'the test could not send at the rate: %.0f/s' % achieved)
        # The flood had an effect: the corner was grabbed, and pinned by the menu, meanwhile.
        self.assertTrue(any(x[2] for x in flood), 'no drag took effect')
        self.assertTrue(any(x[3] for x in flood), 'no menu pin took effect')
        # The NaN poses among the drags never reached the state: the dragged corner stayed finite.
        self.assertTrue(all(x[4] is not None and util.finite_point(x[4]) for x in flood),
                        'the dragged corner became non-finite')
        self.assertGreaterEqual(overall, MIN_RTF, 'real-time factor over the flood %.3f, below %.2f'
                                ' (%d machine stalls seen, longest %.0f ms)'
                                % (overall, MIN_RTF, len(canary.gaps), 1000 * longest))
        if unexplained:
            self.fail('a one-second real-time factor fell below %.2f with no machine stall to '
                      'explain it: %d states from %.1f s to %.1f s into the flood, lowest %.3f'
                      % (MIN_WINDOW_RTF, len(unexplained), unexplained[0][0] - t0,
                         unexplained[-1][0] - t0, min(x[1] for x in unexplained)))
        self.assertLessEqual(growth, MAX_GROWTH_KB, 'VmRSS grew by %d kB: %s' % (growth, ' '.join(
            '%.0f:%d' % c for c in rss_curve)))
        # Still alive, and still stepping.
        s = util.state_listener().wait_next(5.0)
        self.assertIsNotNone(s)
        self.assertTrue(all(util.finite_point(p) for p in s.positions))


if __name__ == '__main__':
    rospy.init_node('test_flood')
    rostest.rosrun('mass_spring_sim', 'flood', FloodTest)
