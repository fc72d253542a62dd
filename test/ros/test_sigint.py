#!/usr/bin/python3
"""SIGINT in the middle of a step: mass_spring_node runs a scene whose outer steps take
thousands of substeps (test/ros/scenes/busy_cloth.yaml, ~outer_step 0.1 s), is interrupted at a
random moment, and must exit within SHUTDOWN_BOUND_S with exit code 0 and no error output; the
next start on the same scene (a restart) must publish ~state again. The last round sends SIGTERM
(what roslaunch escalates to). Prints the measured latencies."""
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import roslib.packages
import rospy
import rospkg
import rostest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mss_test_util as util  # noqa: E402
from mass_spring_sim.msg import State  # noqa: E402

NAME = 'busy_node'
SCENE = os.path.join(rospkg.RosPack().get_path('mass_spring_sim'), 'test', 'ros', 'scenes',
                     'busy_cloth.yaml')
SIGNALS = (signal.SIGINT, signal.SIGINT, signal.SIGINT, signal.SIGTERM)
OUTER_STEP_S = 0.1
SHUTDOWN_BOUND_S = 3.0  # from the signal to the process gone, on a loaded 2-core machine
MIN_SUBSTEPS = 5000     # what makes the outer steps long (seconds of wall time each)
# What must not appear on the node's stderr (roscpp writes warnings there too: those are fine).
BAD_OUTPUT = ('terminate called', 'Segmentation fault', 'Aborted', 'core dumped', '[ERROR]',
              '[FATAL]', 'what():', 'AddressSanitizer')


class SigintTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        found = roslib.packages.find_node('mass_spring_sim', 'mass_spring_node')
        assert found, 'mass_spring_node not built'
        cls.binary = found[0]
        cls.state = util.Latest('/' + NAME + '/state', State)
        seed = int(time.time())
        print('random seed %d' % seed)
        cls.rng = random.Random(seed)

    def start(self, out, err):
        return subprocess.Popen(
            [self.binary, '__name:=' + NAME, '_scene:=' + SCENE, '_outer_step:=%g' % OUTER_STEP_S,
             '_real_time_factor:=0', '_markers_rate:=0', '_state_rate:=20'],
            stdout=out, stderr=err, stdin=subprocess.DEVNULL)

    def test_interrupt_and_restart(self):
        latencies, outer_walls = [], []
        for round_, sig in enumerate(SIGNALS):
            with tempfile.TemporaryFile('w+') as out, tempfile.TemporaryFile('w+') as err:
                mark = self.state.mark()
                proc = self.start(out, err)
                try:
                    # (Re)started on the same scene: ~state comes, and the steps are long.
                    # (The real-time factor is measured over at least a second of wall time.)
                    s = self.state.wait_next(60.0, lambda m: m.step > 0 and
                                             m.real_time_factor > 0.0, since=mark)
                    self.assertIsNotNone(s, 'round %d: no ~state after the start' % round_)
                    self.assertGreaterEqual(s.substeps, MIN_SUBSTEPS)
                    # Wall time of one outer step (measured over the last second or more).
                    outer_wall_s = OUTER_STEP_S / s.real_time_factor
                    # A random moment in the first half of an outer step (~state comes out
                    # between two): a node that only stopped between outer steps would need
                    # at least another half step to exit.
                    self.assertIsNotNone(self.state.wait_next(60.0, lambda m: m.step > s.step))
                    time.sleep(self.rng.uniform(0.0, 0.5 * outer_wall_s))
                    self.assertIsNone(proc.poll(), 'round %d: the node died by itself' % round_)
                    sent = time.time()
                    proc.send_signal(sig)
                    try:
                        rc = proc.wait(timeout=SHUTDOWN_BOUND_S)
                    except subprocess.TimeoutExpired:
                        self.fail('round %d: still running %.1f s after %s' %
                                  (round_, SHUTDOWN_BOUND_S, signal.Signals(sig).name))
                    latencies.append(time.time() - sent)
                    outer_walls.append(outer_wall_s)
                    # Stopped between two substeps, not at the end of the outer step.
                    self.assertLess(latencies[-1], max(0.8, 0.5 * outer_wall_s),
                                    'round %d: %.2f s to exit, an outer step takes %.2f s' %
                                    (round_, latencies[-1], outer_wall_s))
                finally:
                    if proc.poll() is None:
                        proc.kill()
                        proc.wait()
                err.seek(0)
                stderr = err.read()
                self.assertEqual(rc, 0, 'round %d: exit code %d after %s; stderr:\n%s' %
                                 (round_, rc, signal.Signals(sig).name, stderr[-2000:]))
                for bad in BAD_OUTPUT:
                    self.assertNotIn(bad, stderr, 'round %d: stderr:\n%s' % (round_, stderr[-2000:]))
        print('substeps per outer step %d, wall time per outer step [s]: %s; '
              'shutdown latency [s]: %s (max %.3f)' %
              (s.substeps, ' '.join('%.2f' % t for t in outer_walls),
               ' '.join('%.3f' % t for t in latencies), max(latencies)))


if __name__ == '__main__':
    rospy.init_node('test_sigint')
    rostest.rosrun('mass_spring_sim', 'sigint', SigintTest)
