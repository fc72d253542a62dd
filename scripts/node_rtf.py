#!/usr/bin/python3
"""Subscribes to a running mass_spring_node as rviz would and reports what it achieves.

   scripts/node_rtf.py --node /mass_spring_node --seconds 20 --label cloth64

Subscribes to ~markers (visualization_msgs/MarkerArray) and ~state (mass_spring_sim/State) and
to /diagnostics. The node serialises and sends every message in full, as it does for rviz; this
script takes them as raw bytes (rospy.AnyMsg) and decodes only every --decode_every-th ~state
(plus the first marker array, for its point count): decoding 60 000 points in Python costs more
CPU than the node's own step, and on a 2-core machine that would be measured as the node's
slowness. After a warm-up of 3 s it counts messages for --seconds of wall time and prints:

  label: real-time factor mean X (min Y, from ~state), sim/wall Z, markers A Hz, state B Hz, ...

The real-time factor is the node's own figure (State.real_time_factor, measured over its last
second); sim/wall is the simulated time advanced over the window divided by the wall time.
"""
import argparse
import sys
import threading
import time

import rospy
from diagnostic_msgs.msg import DiagnosticArray
from visualization_msgs.msg import MarkerArray
from mass_spring_sim.msg import State


class Counter:
    def __init__(self, decode_every):
        self.lock = threading.Lock()
        self.counting = False
        self.decode_every = decode_every
        self.markers = 0
        self.marker_bytes = 0
        self.marker_points = None
        self.states = 0
        self.state_bytes = 0
        self.rtf = []
        self.sim_first = None
        self.sim_last = None
        self.substeps = None
        self.time_step = None
        self.diag_rtf = []

    def on_markers(self, raw):
        if self.marker_points is None:
            msg = MarkerArray()
            msg.deserialize(raw._buff)
            self.marker_points = sum(len(m.points) for m in msg.markers)
        with self.lock:
            if self.counting:
                self.markers += 1
                self.marker_bytes += len(raw._buff)

    def on_state(self, raw):
        with self.lock:
            if not self.counting:
                return
            self.states += 1
            self.state_bytes += len(raw._buff)
            decode = (self.states - 1) % self.decode_every == 0
        if not decode:
            return
        msg = State()
        msg.deserialize(raw._buff)
        with self.lock:
            self.rtf.append(msg.real_time_factor)
            if self.sim_first is None:
                self.sim_first = (msg.sim_time, time.monotonic())
            self.sim_last = (msg.sim_time, time.monotonic())
            self.substeps = msg.substeps
            self.time_step = msg.time_step

    def on_diagnostics(self, msg):
        for status in msg.status:
            for kv in status.values:
                if kv.key == "real-time factor (measured)":
                    try:
                        value = float(kv.value)
                    except ValueError:
                        continue
                    with self.lock:
                        if self.counting:
                            self.diag_rtf.append(value)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--node", default="/mass_spring_node")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--warmup", type=float, default=3.0)
    ap.add_argument("--label", default="node")
    ap.add_argument("--decode_every", type=int, default=10)
    a = ap.parse_args(rospy.myargv()[1:])
    rospy.init_node("node_rtf_probe", anonymous=True, disable_signals=True)
    c = Counter(max(1, a.decode_every))
    rospy.Subscriber(a.node + "/markers", rospy.AnyMsg, c.on_markers, queue_size=10)
    rospy.Subscriber(a.node + "/state", rospy.AnyMsg, c.on_state, queue_size=100)
    rospy.Subscriber("/diagnostics", DiagnosticArray, c.on_diagnostics, queue_size=10)
    time.sleep(a.warmup)
    with c.lock:
        c.counting = True
    start = time.monotonic()
    time.sleep(a.seconds)
    with c.lock:
        c.counting = False
        wall = time.monotonic() - start
        if not c.rtf:
            print(f"{a.label}: no ~state received in {wall:.1f} s", flush=True)
            return 1
        # Simulated time over the wall time between the first and the last decoded ~state.
        sim_wall = ((c.sim_last[0] - c.sim_first[0]) / (c.sim_last[1] - c.sim_first[1])
                    if c.sim_last[1] > c.sim_first[1] else float("nan"))
        diag = (f", /diagnostics real-time factor mean {sum(c.diag_rtf) / len(c.diag_rtf):.3f}"
                if c.diag_rtf else "")
        print(f"{a.label}: real-time factor mean {sum(c.rtf) / len(c.rtf):.3f} "
              f"(min {min(c.rtf):.3f}, from ~state), sim/wall {sim_wall:.3f}, "
              f"markers {c.markers / wall:.1f} Hz ({c.marker_points} points, "
              f"{c.marker_bytes / wall / 1e6:.1f} MB/s), "
              f"state {c.states / wall:.1f} Hz ({c.state_bytes / wall / 1e6:.1f} MB/s), "
              f"dt {c.time_step:.3g} s, {c.substeps} substeps per outer step{diag}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
