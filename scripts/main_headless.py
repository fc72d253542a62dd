#!/usr/bin/python3
"""The main job on a machine without a display: the default cloth with the node and the real
rviz under Xvfb, a short scripted interaction through the node's services, a bag of it, and
pictures of rviz.

    scripts/main_headless.py OUTDIR [SCENE.yaml]     (scripts/main_headless.sh sources the workspace)

The interaction, on the default 20 x 20 cloth hanging from nodes 0 and 19:
  1. it hangs for a moment;
  2. ~grab takes the free corner 380 (row 19, column 0) and drags it along a path for 3 s;
  3. ~pin pins it where it was dragged to, ~release lets the grab go;
  4. ~cut removes a row of ten nodes in the middle (a slit), and the cloth settles.
OUTDIR gets session.bag (~state and ~events), rviz_1_hanging.png .. rviz_4_cut.png,
cloth_animation.gif (rviz frames through the run) and the logs in OUTDIR/logs/.
"""
import glob
import math
import os
import shutil
import subprocess
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import headless_rviz as hr  # noqa: E402

NODE = '/mass_spring_node'
BODY = 'cloth'
CORNER = 380                     # row 19, column 0 of the default cloth: a free corner
CUT = list(range(205, 215))      # row 10, columns 5..14: a slit across the middle


def main():
    if len(sys.argv) < 2:
        print('usage: main_headless.py OUTDIR [SCENE.yaml]')
        return 2
    out = os.path.abspath(sys.argv[1])
    scene = os.path.abspath(sys.argv[2]) if len(sys.argv) > 2 else None
    os.makedirs(out, exist_ok=True)
    logs = os.path.join(out, 'logs')
    frames_dir = os.path.join(logs, 'frames')
    shutil.rmtree(frames_dir, ignore_errors=True)
    os.makedirs(frames_dir)
    t0 = time.time()

    def log(msg):
        print('[headless %5.1fs] %s' % (time.time() - t0, msg), flush=True)

    s = hr.Session(workdir=logs, log=log)
    recording = threading.Event()
    try:
        s.start_xvfb()
        s.start_roscore()
        import rospy
        # ~state at 25 Hz (default 100) keeps the bag small; private parameters set before the
        # launch survive it.
        rospy.set_param(NODE + '/state_rate', 25.0)
        args = ['scene:=' + scene] if scene else []
        s.roslaunch('cloth.launch', *args)
        if not s.wait_nodes([NODE, '/rviz'], timeout_s=60.0):
            raise RuntimeError('the node and rviz did not both start within 60 s')
        bag = os.path.join(out, 'session.bag')
        s.spawn('rosbag', ['rosbag', 'record', '-O', bag, NODE + '/state', NODE + '/events'])

        from mass_spring_sim import srv
        from mass_spring_sim.msg import State
        rospy.init_node('mss_headless_main', anonymous=True, disable_signals=True)
        for name in ('grab', 'pin', 'release', 'cut'):
            rospy.wait_for_service(NODE + '/' + name, timeout=20.0)
        grab = rospy.ServiceProxy(NODE + '/grab', srv.Grab)
        pin = rospy.ServiceProxy(NODE + '/pin', srv.Pin)
        release = rospy.ServiceProxy(NODE + '/release', srv.Release)
        cut = rospy.ServiceProxy(NODE + '/cut', srv.Cut)
        st = rospy.wait_for_message(NODE + '/state', State, timeout=10.0)
        first = st.body_first_node[list(st.body_names).index(BODY)]
        time.sleep(4.0)  # rviz's first frames

        # Frames for the animation, every 0.5 s while the interaction runs.
        def record_frames():
            k = 0
            while recording.is_set():
                try:
                    s.screenshot(os.path.join(frames_dir, 'frame_%03d.png' % k))
                    k += 1
                except Exception as exc:  # a missed frame is not fatal
                    log('frame %d: %s' % (k, exc))
                time.sleep(0.5)
        recording.set()
        frames = threading.Thread(target=record_frames)
        frames.start()

        shots = []

        def shot(name):
            path = os.path.join(out, name)
            s.screenshot(path)
            shots.append(name)
            log('screenshot %s' % name)

        time.sleep(2.0)
        shot('rviz_1_hanging.png')

        st = rospy.wait_for_message(NODE + '/state', State, timeout=5.0)
        p = st.positions[first + CORNER]
        start = (p.x, p.y, p.z)
        # Drag the corner out and up along a quarter circle for 3 s, at 20 Hz.
        n = 60
        for k in range(n + 1):
            a = 0.5 * math.pi * k / n
            target = {'x': start[0] - 0.4 * math.sin(a), 'y': start[1] + 0.2 * math.sin(a),
                      'z': start[2] + 0.5 * (1.0 - math.cos(a))}
            r = grab(body=BODY, node=CORNER, target=_point(target))
            if not r.success:
                raise RuntimeError('~grab: ' + r.message)
            time.sleep(0.05)
        log('dragged node %d to (%.2f, %.2f, %.2f)' % (CORNER, target['x'], target['y'], target['z']))
        time.sleep(1.0)
        shot('rviz_2_dragged.png')

        r = pin(body=BODY, nodes=[CORNER], pinned=True, positions=[_point(target)])
        if not r.success:
            raise RuntimeError('~pin: ' + r.message)
        r = release(body=BODY, node=CORNER)
        if not r.success:
            raise RuntimeError('~release: ' + r.message)
        log('pinned node %d there and released the grab' % CORNER)
        time.sleep(2.0)
        shot('rviz_3_pinned.png')

        r = cut(body=BODY, nodes=CUT)
        if not r.success:
            raise RuntimeError('~cut: ' + r.message)
        log('cut nodes %s: %d springs removed' % (CUT, r.springs_removed))
        time.sleep(3.0)
        shot('rviz_4_cut.png')
        recording.clear()
        frames.join()

        gif = os.path.join(out, 'cloth_animation.gif')
        frame_files = sorted(glob.glob(os.path.join(frames_dir, 'frame_*.png')))
        if frame_files:
            # The 3-D view only (the left dock and the status bar cropped off), half size.
            subprocess.run([hr.CONVERT, '-delay', '25', '-loop', '0'] + frame_files +
                           ['-crop', '900x800+362+62', '+repage', '-resize', '50%',
                            '-layers', 'Optimize', gif], check=True, timeout=60)
        log('%d frames in the animation' % len(frame_files))
    except Exception as exc:
        log('FAILED: %s (logs in %s)' % (exc, logs))
        return 1
    finally:
        recording.clear()
        s.stop()  # rosbag gets SIGINT first and closes the bag
    print('[headless] done in %.0f s; results in %s:' % (time.time() - t0, out))
    for name in ['session.bag'] + shots + ['cloth_animation.gif']:
        path = os.path.join(out, name)
        if os.path.exists(path):
            print('  %-22s %8d bytes' % (name, os.path.getsize(path)))
    return 0


def _point(d):
    from geometry_msgs.msg import Point
    return Point(x=d['x'], y=d['y'], z=d['z'])


if __name__ == '__main__':
    sys.exit(main())
