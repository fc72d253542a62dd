#!/usr/bin/python3
"""A private headless ROS session for the end-to-end test and the headless main job.

Starts (each in its own process group, so that everything can be stopped even on failure):
Xvfb on a free display (Xvfb -displayfd picks it), a roscore on a free port, and roslaunch of a
shipped launch file (the node and the real rviz). Then: waits for nodes, takes screenshots with
ImageMagick's `import`, drives the mouse with xdotool, and writes JUnit XML.

The caller's environment must already hold the workspace (source devel/setup.bash): the message
modules of mass_spring_sim and `rospack find mass_spring_sim` come from it.
No test cases here.
"""
import os
import signal
import socket
import subprocess
import tempfile
import time
import xml.etree.ElementTree as ET

import numpy as np

# ImageMagick's, explicitly: /usr/local/bin/convert is another program on some machines.
CONVERT = '/usr/bin/convert'
IMPORT = '/usr/bin/import'
SCREEN_W, SCREEN_H = 1280, 1024


def free_port():
    s = socket.socket()
    s.bind(('127.0.0.1', 0))
    port = s.getsockname()[1]
    s.close()
    return port


class Session(object):
    """Owns every process it starts; stop() (also on SIGTERM / SIGINT) ends them all."""

    def __init__(self, workdir=None, log=print):
        self.workdir = workdir or tempfile.mkdtemp(prefix='mss_e2e_')
        os.makedirs(self.workdir, exist_ok=True)
        self.log = log
        self.procs = []  # (name, Popen), started in order, stopped in reverse
        self.env = dict(os.environ)
        # Debian's python3 and ROS tools first (a pyenv python3 has no ROS modules).
        self.env['PATH'] = '/usr/bin:/bin:' + self.env.get('PATH', '')
        self.env['ROS_HOME'] = os.path.join(self.workdir, 'ros_home')
        self.env['ROS_LOG_DIR'] = os.path.join(self.workdir, 'ros_log')
        self.env.pop('ROS_IP', None)
        self.env['ROS_HOSTNAME'] = 'localhost'
        self.display = None
        self._old_handlers = {}
        for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
            self._old_handlers[sig] = signal.signal(sig, self._on_signal)

    def _on_signal(self, signum, _frame):
        self.log('[session] signal %d: stopping everything' % signum)
        self.stop()
        raise SystemExit(128 + signum)

    # --- processes ------------------------------------------------------------------------
    def spawn(self, name, args, **kwargs):
        logf = open(os.path.join(self.workdir, name + '.log'), 'wb')
        p = subprocess.Popen(args, env=self.env, stdout=logf, stderr=subprocess.STDOUT,
                             stdin=subprocess.DEVNULL, start_new_session=True, **kwargs)
        logf.close()
        self.procs.append((name, p))
        return p

    def stop(self):
        """SIGINT to each process group (roslaunch and rosbag close cleanly), then TERM, KILL."""
        while self.procs:
            self._stop_group(self.procs.pop()[1])
        for sig, h in self._old_handlers.items():
            signal.signal(sig, h)
        self._old_handlers = {}

    def stop_one(self, proc):
        """Stops one process this session started (e.g. a roslaunch, to launch another)."""
        self.procs = [(n, p) for n, p in self.procs if p is not proc]
        self._stop_group(proc)

    @staticmethod
    def _stop_group(p):
        for sig, wait_s in ((signal.SIGINT, 8.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 2.0)):
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                break
            try:
                p.wait(timeout=wait_s)
                # The leader is gone; its children (same group) get the same signal once more.
                try:
                    os.killpg(p.pid, signal.SIGKILL if sig == signal.SIGKILL else sig)
                except ProcessLookupError:
                    pass
                break
            except subprocess.TimeoutExpired:
                continue
        try:
            os.killpg(p.pid, signal.SIGKILL)  # anything left in the group
        except ProcessLookupError:
            pass

    def check_alive(self):
        for name, p in self.procs:
            if p.poll() is not None:
                raise RuntimeError('%s exited with code %s (log: %s)' % (
                    name, p.returncode, os.path.join(self.workdir, name + '.log')))

    # --- X, master, launch ----------------------------------------------------------------
    def start_xvfb(self, timeout_s=15.0):
        r, w = os.pipe()
        self.spawn('xvfb', ['Xvfb', '-displayfd', str(w), '-screen', '0',
                            '%dx%dx24' % (SCREEN_W, SCREEN_H), '-nolisten', 'tcp'],
                   pass_fds=(w,))
        os.close(w)
        deadline = time.time() + timeout_s
        data = b''
        while time.time() < deadline and not data.endswith(b'\n'):
            chunk = os.read(r, 16)  # Xvfb writes the display number and a newline when ready
            if not chunk:
                break
            data += chunk
        os.close(r)
        if not data.strip():
            raise RuntimeError('Xvfb did not report a display')
        self.display = ':' + data.decode().strip()
        self.env['DISPLAY'] = self.display
        self.log('[session] Xvfb on display %s' % self.display)
        return self.display

    def start_roscore(self, timeout_s=30.0):
        port = free_port()
        uri = 'http://localhost:%d' % port
        self.env['ROS_MASTER_URI'] = uri
        # This process talks to the same master (rospy reads these at init_node).
        for k in ('ROS_MASTER_URI', 'ROS_HOSTNAME', 'ROS_HOME', 'ROS_LOG_DIR'):
            os.environ[k] = self.env[k]
        os.environ.pop('ROS_IP', None)
        self.spawn('roscore', ['roscore', '-p', str(port)])
        import rosgraph
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            self.check_alive()
            try:
                rosgraph.Master('/mss_e2e', master_uri=uri).getPid()
                # rosout and the parameter server come with roscore; wait for /rosout too.
                if '/rosout' in self.node_names():
                    self.log('[session] roscore at %s' % uri)
                    return uri
            except Exception:  # not up yet
                pass
            time.sleep(0.3)
        raise RuntimeError('roscore did not come up within %.0f s' % timeout_s)

    def node_names(self):
        import rosgraph
        state = rosgraph.Master('/mss_e2e', master_uri=self.env['ROS_MASTER_URI']).getSystemState()
        names = set()
        for group in state:
            for _topic, nodes in group:
                names.update(nodes)
        return names

    def roslaunch(self, launch_file, *args):
        return self.spawn('roslaunch', ['roslaunch', 'mass_spring_sim', launch_file] + list(args))

    def wait_nodes(self, names, timeout_s):
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            self.check_alive()
            have = self.node_names()
            if all(n in have for n in names):
                return True
            time.sleep(0.5)
        return False

    # --- screen and mouse -----------------------------------------------------------------
    def screenshot(self, path):
        """Writes the whole screen to `path` (PNG) and returns it as an H x W x 3 uint8 array."""
        subprocess.run([IMPORT, '-window', 'root', path], env=self.env, check=True, timeout=20,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        ppm = subprocess.run([CONVERT, path, '-depth', '8', 'ppm:-'], env=self.env, check=True,
                             timeout=20, stdout=subprocess.PIPE).stdout
        return parse_ppm(ppm)

    def xdotool(self, *args):
        subprocess.run(['xdotool'] + [str(a) for a in args], env=self.env, check=True, timeout=10,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def drag(self, start, end, steps=12, step_s=0.08, hold_s=None, during=None):
        """Presses button 1 at `start`, moves to `end` in `steps`, optionally runs during() while
        still pressed, then releases."""
        x0, y0 = start
        x1, y1 = end
        self.xdotool('mousemove', x0 + 3, y0 + 3)  # hover first: rviz picks on mouse motion
        time.sleep(0.3)
        self.xdotool('mousemove', x0, y0)
        time.sleep(0.3)
        self.xdotool('mousedown', 1)
        time.sleep(0.4)
        for k in range(1, steps + 1):
            self.xdotool('mousemove', int(round(x0 + (x1 - x0) * k / steps)),
                         int(round(y0 + (y1 - y0) * k / steps)))
            time.sleep(step_s)
        if hold_s:
            time.sleep(hold_s)
        try:
            if during is not None:
                during()
        finally:
            self.xdotool('mouseup', 1)


def parse_ppm(data):
    """Binary PPM (P6, maxval 255) to an H x W x 3 uint8 array."""
    fields = []
    pos = 0
    while len(fields) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b'#':
            pos = data.index(b'\n', pos) + 1
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    pos += 1  # one whitespace byte after maxval
    if fields[0] != b'P6' or int(fields[3]) != 255:
        raise ValueError('not an 8-bit P6 PPM')
    w, h = int(fields[1]), int(fields[2])
    return np.frombuffer(data, dtype=np.uint8, count=w * h * 3, offset=pos).reshape(h, w, 3)


def surface_mask(img):
    """Pixels of the cloth surface colour: the ~markers surface is (0.35, 0.65, 1.0) RGB, lit by
    rviz's default light, so its shades are a light blue (blue well above red, green between)."""
    r = img[:, :, 0].astype(np.int16)
    g = img[:, :, 1].astype(np.int16)
    b = img[:, :, 2].astype(np.int16)
    return (b >= 150) & (b - r >= 60) & (g - r >= 25) & (b >= g)


def dense_mask(mask, half=10, fraction=0.6):
    """Pixels whose (2*half+1)^2 neighbourhood is at least `fraction` mask: the cloth's area
    (its spring lines and node dots break the surface colour up; text in the panels is sparse)."""
    c = np.pad(mask.astype(np.int32), ((1, 0), (1, 0))).cumsum(0).cumsum(1)
    h, w = mask.shape
    y0 = np.clip(np.arange(h) - half, 0, h)
    y1 = np.clip(np.arange(h) + half + 1, 0, h)
    x0 = np.clip(np.arange(w) - half, 0, w)
    x1 = np.clip(np.arange(w) + half + 1, 0, w)
    s = c[y1][:, x1] - c[y0][:, x1] - c[y1][:, x0] + c[y0][:, x0]
    return mask & (s >= fraction * (2 * half + 1) ** 2)


def interior_point(mask, half=10):
    """A pixel (x, y) well inside the mask's dense area, nearest that area's centroid; None if
    the mask has no dense area."""
    dense = dense_mask(mask, half)
    ys, xs = np.nonzero(dense)
    if len(xs) == 0:
        return None
    k = ((xs - xs.mean()) ** 2 + (ys - ys.mean()) ** 2).argmin()
    return int(xs[k]), int(ys[k])


def write_junit(path, suite, cases):
    """cases: list of (name, seconds, failure message); None or '' is a pass (as report_cases
    counts them)."""
    failures = sum(1 for c in cases if c[2])
    ts = ET.Element('testsuite', name=suite, tests=str(len(cases)), failures=str(failures),
                    errors='0', time='%.3f' % sum(c[1] for c in cases))
    for name, seconds, failure in cases:
        tc = ET.SubElement(ts, 'testcase', classname=suite, name=name, time='%.3f' % seconds)
        if failure:
            f = ET.SubElement(tc, 'failure', message=failure.splitlines()[0][:200])
            f.text = failure
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    ET.ElementTree(ts).write(path, encoding='utf-8', xml_declaration=True)


def report_cases(path, suite, cases):
    """Writes the cases to `path` (write_junit), prints 'N passed, N failed; results in PATH' and
    returns the exit code: 1 if any failed."""
    write_junit(path, suite, cases)
    failed = sum(1 for c in cases if c[2])
    print('%d passed, %d failed; results in %s' % (len(cases) - failed, failed, path))
    return 1 if failed else 0
