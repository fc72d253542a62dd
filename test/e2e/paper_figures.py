#!/usr/bin/python3
"""The paper's four figures, reproduced with the node and the real rviz under Xvfb, each done as
a person does it with the mouse (rviz's Interact tool: drags, right-click menu, pin handles), and
each checked for what the figure shows. The node runs with ~drag_mode paper (the node nearest
the ray from the camera through the pointer is moved to the pointer) and the wire model is drawn
as the paper draws it: springs as lines (config/paper_cloth.rviz, config/paper_cube.rviz).

    test/e2e/paper_figures.py OUTDIR [--figures DIR]

Writes OUTDIR/paper-figures.xml (JUnit, one case per figure), the panels and logs to
OUTDIR/paper-figures/ and, with --figures, DIR/fig1.png ... fig4.png (scripts/paper_figures.sh
writes docs/paper/). Needs the workspace in the environment (source devel/setup.bash).

  Fig. 1  the cloth hanging, then its lower right node dragged far away: the node is the one
          nearest the pointer's ray and ends exactly at the pointer's point.
  Fig. 2  the cube, no fixed node, dragged by a corner into large rigid-body motion: its centre
          of mass moves by more than its size while its strain stays bounded.
  Fig. 3  the Fig. 1 cloth with three more nodes fixed during the run (Pin here) and moved
          around by their handles: each at its handle's last position.
  Fig. 4  nodes cut off the cloth and the cube (Cut here): their springs gone, the pieces free
          (the cloth's corner falls; the cube's top front edge, dragged, leaves the cube behind).

The node starts paused (~start_paused) and moves only when this script calls ~step, between
mouse moves while a button is held: every run is the same. Screen positions of nodes come from
the rviz config's orbit view (View below), checked against the 3-D point rviz reports.
"""
import math
import os
import subprocess
import sys
import time
import traceback

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, '..', '..'))
sys.path.insert(0, os.path.join(ROOT, 'scripts'))
sys.path.insert(0, HERE)
import headless_rviz as hr  # noqa: E402
from test_rviz_e2e import Feedback, LatestState  # noqa: E402

NODE = '/mass_spring_node'
MOUSE_DOWN, MOUSE_UP, POSE_UPDATE, MENU_SELECT = 4, 5, 1, 2
PIN_HERE, CUT_HERE = 1, 3  # menu entries, in the order of src/ros/interaction.cpp
BACKGROUND = (48, 48, 48)  # the rviz configs' background colour
MONTAGE = '/usr/bin/montage'
TOTAL_BUDGET_S = 300.0


class View(object):
    """rviz's orbit camera of a .rviz config, and the render panel on the screen: projects
    points of the fixed frame to screen pixels (rviz's camera: Ogre's vertical field of view,
    45 degrees, the panel's aspect ratio)."""

    FOV_Y = math.pi / 4.0

    def __init__(self, rviz_config):
        with open(rviz_config) as f:
            view = yaml.safe_load(f)['Visualization Manager']['Views']['Current']
        fp = view['Focal Point']
        self.focal = np.array([fp['X'], fp['Y'], fp['Z']], dtype=float)
        d, yaw, pitch = view['Distance'], view['Yaw'], view['Pitch']
        # rviz's OrbitViewController: the eye at focal + distance * (cos yaw cos pitch, ...).
        self.eye = self.focal + d * np.array([math.cos(yaw) * math.cos(pitch),
                                              math.sin(yaw) * math.cos(pitch), math.sin(pitch)])
        self.fwd = (self.focal - self.eye) / np.linalg.norm(self.focal - self.eye)
        right = np.cross(self.fwd, [0.0, 0.0, 1.0])
        self.right = right / np.linalg.norm(right)
        self.up = np.cross(self.right, self.fwd)
        self.panel = None  # x0, y0, width, height on the screen

    def find_panel(self, img):
        """The render panel: the bounding box of the background colour."""
        m = np.all(img == np.array(BACKGROUND, dtype=np.uint8), axis=2)
        # Columns and rows mostly of that colour (a colour swatch elsewhere is small).
        cols = np.nonzero(m.sum(axis=0) > 0.3 * m.shape[0])[0]
        rows = np.nonzero(m.sum(axis=1) > 0.3 * m.shape[1])[0]
        if len(cols) < 200 or len(rows) < 200:
            raise AssertionError('no rviz render panel on the screen')
        x0, x1, y0, y1 = cols.min(), cols.max(), rows.min(), rows.max()
        self.panel = (int(x0), int(y0), int(x1 - x0 + 1), int(y1 - y0 + 1))
        return self.panel

    def project(self, p):
        x0, y0, w, h = self.panel
        r = np.asarray(p, dtype=float) - self.eye
        depth = r.dot(self.fwd)
        t = math.tan(self.FOV_Y / 2.0)
        nx = r.dot(self.right) / depth / (t * w / h)
        ny = r.dot(self.up) / depth / t
        return int(round(x0 + (1.0 + nx) * w / 2.0)), int(round(y0 + (1.0 - ny) * h / 2.0))

    def crop(self, src, dst, box=None):
        """The render panel (or `box` x0, y0, x1, y1 inside it) of a screenshot, to dst."""
        x0, y0, w, h = self.panel
        if box is not None:
            x0, y0, w, h = box[0], box[1], box[2] - box[0], box[3] - box[1]
        subprocess.run([hr.CONVERT, src, '-crop', '%dx%d+%d+%d' % (w, h, x0, y0), '+repage',
                        dst], check=True, timeout=30)
        return dst


def xyz(p):
    return np.array([p.x, p.y, p.z], dtype=float)


class Rig(object):
    """One launch (node + rviz) of the running session, with what the figures use."""

    def __init__(self, s, launch, rviz_config, body, log):
        import rospy
        self.s, self.body, self.log = s, body, log
        rospy.set_param(NODE + '/start_paused', True)
        self.proc = s.roslaunch(launch, 'drag_mode:=paper', 'rviz_config:=' + rviz_config)
        if not s.wait_nodes([NODE, '/rviz'], timeout_s=60.0):
            raise RuntimeError('the node and rviz are not both up after 60 s')
        from mass_spring_sim import srv
        from mass_spring_sim.msg import State
        from std_srvs.srv import Trigger
        from visualization_msgs.msg import InteractiveMarkerFeedback
        if not getattr(Rig, 'ros_up', False):
            rospy.init_node('mss_paper_figures', anonymous=True, disable_signals=True)
            Rig.ros_up = True
        self.fb = Feedback(rospy, InteractiveMarkerFeedback)
        self.state = LatestState(rospy, State)
        for name in ('step', 'reset'):
            rospy.wait_for_service(NODE + '/' + name, timeout=20.0)
        self._step = rospy.ServiceProxy(NODE + '/step', srv.Step)
        self.reset = rospy.ServiceProxy(NODE + '/reset', Trigger)
        self.view = View(rviz_config)
        self.strains = None
        st = self.state.next(10.0)
        if not st.paused:
            raise RuntimeError('the node is not paused (~start_paused was not read)')
        self.first = st.body_first_node[list(st.body_names).index(body)]
        self.count = st.body_node_count[list(st.body_names).index(body)]
        time.sleep(4.0)  # rviz's first frames (software rendering)
        deadline = time.time() + 20.0
        while True:
            try:
                self.view.find_panel(self.shot('panel.png'))
                break
            except AssertionError:
                if time.time() > deadline:
                    raise
                time.sleep(1.0)
        log('render panel at %s' % (self.view.panel,))

    def close(self):
        for sub in (self.fb.sub, self.state.sub):
            sub.unregister()
        self.s.stop_one(self.proc)

    def shot(self, name):
        return self.s.screenshot(os.path.join(self.s.workdir, name))

    def step(self, n):
        while n > 0:
            r = self._step(steps=min(n, 20000))
            if not r.success:
                raise AssertionError('~step: %s' % r.message)
            n -= r.steps_taken
        if self.strains is not None:  # watched: the largest strain after every ~step
            self.strains.append(self.state.next().max_strain)

    def now(self):
        """A state published after everything so far was applied."""
        self.state.next()
        return self.state.next()

    def pos(self, st, node):
        return xyz(st.positions[self.first + node])

    def flags(self, st, name):
        return list(getattr(st, name)[self.first:self.first + self.count])

    def pixel(self, node, st=None):
        return self.view.project(self.pos(st or self.now(), node))

    def panel(self, name, settle_s=1.2):
        """A screenshot of the render panel, after rviz has drawn the last state."""
        time.sleep(settle_s)
        full = os.path.join(self.s.workdir, name + '_screen.png')
        self.s.screenshot(full)
        return self.view.crop(full, os.path.join(self.s.workdir, name + '.png'))

    def hover(self, px):
        self.s.xdotool('mousemove', px[0] + 3, px[1] + 3)  # rviz picks on mouse motion
        time.sleep(0.25)
        self.s.xdotool('mousemove', px[0], px[1])
        time.sleep(0.25)

    def drag(self, start, moves, steps_per_move, marker, hold_steps=0, before_up=None):
        """Presses button 1 at `start`, moves through the pixels `moves`, stepping the world
        after each; optionally steps `hold_steps` and calls before_up(down, last) with the
        button still down, then releases. `marker` is the interactive marker expected to get
        the press, or a tuple of them. Returns (MOUSE_DOWN, last POSE_UPDATE) feedback; the
        marker pressed is down.marker_name."""
        markers = (marker,) if isinstance(marker, str) else tuple(marker)
        down = None
        for attempt in (1, 2, 3, 4):  # rviz may miss a press right after its markers changed
            since = self.fb.mark()
            self.hover(start)
            self.s.xdotool('mousedown', 1)
            deadline = time.time() + 2.0
            while down is None and time.time() < deadline:
                down = next((m for m in self.fb.msgs[since:] if m.event_type == MOUSE_DOWN
                             and m.marker_name in markers), None)
                time.sleep(0.05)
            if down is not None:
                break
            self.s.xdotool('mouseup', 1)
            pressed = sorted({m.marker_name for m in self.fb.msgs[since:]
                              if m.event_type == MOUSE_DOWN})
            self.log('no MOUSE_DOWN on %s at %s (pressed: %s); again' % (markers, start, pressed))
            self.s.xdotool('mousemove', start[0] - 40, start[1] - 40)  # away, then back
            time.sleep(1.0 * attempt)
        if down is None:
            raise AssertionError('rviz sent no MOUSE_DOWN on %s at %s' % (markers, start))
        try:
            for px in moves:
                self.s.xdotool('mousemove', px[0], px[1])
                time.sleep(0.12)  # rviz's POSE_UPDATE reaches the node
                self.step(steps_per_move)
            self.quiet()
            self.step(max(hold_steps, 1))
            last = self.last(since, POSE_UPDATE, down.marker_name)
            if before_up is not None:
                before_up(down, last)
        finally:
            self.s.xdotool('mouseup', 1)
        self.quiet()
        self.step(1)  # MOUSE_UP applied
        return down, last

    def quiet(self, quiet_s=0.4, timeout_s=5.0):
        """Waits until rviz's feedback has said nothing new for quiet_s: the node has taken it
        all (its loop takes feedback between steps), so a ~step now applies the last pointer
        position."""
        def events():
            # While a drag is held rviz keeps sending KEEP_ALIVE (0) and the same POSE_UPDATE:
            # what counts is any other event, and the last pose.
            with self.fb.lock:
                others = sum(1 for m in self.fb.msgs if m.event_type not in (0, POSE_UPDATE))
                poses = [m.pose.position for m in self.fb.msgs if m.event_type == POSE_UPDATE]
            last = (poses[-1].x, poses[-1].y, poses[-1].z) if poses else None
            return others, last

        deadline = time.time() + timeout_s
        count, since = events(), time.time()
        while time.time() < deadline:
            time.sleep(0.05)
            now = events()
            if now != count:
                count, since = now, time.time()
            elif time.time() - since >= quiet_s:
                return
        raise AssertionError('rviz kept sending feedback for %.0f s' % timeout_s)

    def last(self, since, event, marker):
        with self.fb.lock:
            msgs = [m for m in self.fb.msgs[since:]
                    if m.event_type == event and m.marker_name == marker]
        return msgs[-1] if msgs else None

    def menu(self, px, entry, node):
        """Right-click at px, choose menu entry `entry` (1-based); the pick must be `node`."""
        flag = {PIN_HERE: 'pinned', CUT_HERE: 'alive'}[entry]
        want = entry == PIN_HERE
        last_error = None
        for attempt in (1, 2):
            since = self.fb.mark()
            self.hover(px)
            self.s.xdotool('click', 3)
            time.sleep(0.7)
            for _ in range(entry):  # Qt's popup has the keyboard; Down walks the entries
                self.s.xdotool('key', 'Down')
            self.s.xdotool('key', 'Return')
            sel = self.fb.wait(since, MENU_SELECT, 3.0, self.body)
            self.quiet(0.2)
            self.step(1)
            st = self.now()
            if sel is not None and bool(self.flags(st, flag)[node]) == want:
                return sel
            got = [k for k, (a, b) in enumerate(zip(self.flags(st, flag), self.before_flags))
                   if a != b] if hasattr(self, 'before_flags') else []
            last_error = AssertionError('menu entry %d at %s did not pick node %d (changed: %s)'
                                        % (entry, px, node, got))
            self.s.xdotool('key', 'Escape')
            self.log('menu attempt %d failed: %s' % (attempt, last_error))
        raise last_error


def hang(rig, seconds=20.0):
    rig.reset()
    rig.step(int(round(seconds / 0.001)))
    return rig.now()


def pointer_point(down, last):
    """The pointer's 3-D point while dragging: the MOUSE_DOWN point, moved as rviz moved the
    marker (drag_geometry.h)."""
    p = xyz(down.mouse_point)
    if last is not None:
        p = p + xyz(last.pose.position) - xyz(down.pose.position)
    return p


def line(start, delta, n):
    return [(int(round(start[0] + delta[0] * k / n)), int(round(start[1] + delta[1] * k / n)))
            for k in range(1, n + 1)]


# --- the figures ------------------------------------------------------------------------------
CLOTH_COLS = 20
LOWER_RIGHT = 19 * CLOTH_COLS + 19  # (row 19, column 19): bottom right as the cloth hangs


def fig1(rig, log):
    hang(rig)
    panels = [rig.panel('fig1_a_hanging')]
    start = rig.pixel(LOWER_RIGHT)
    checks = {}

    def at_pointer(down, last):
        st = rig.now()
        grabbed = [k for k, g in enumerate(rig.flags(st, 'grabbed')) if g]
        checks['grabbed'] = grabbed
        checks['pointer'] = pointer_point(down, last)
        checks['node'] = rig.pos(st, LOWER_RIGHT)
        panels.append(rig.panel('fig1_c_dragged_far'))

    moves = line(start, (330, 60), 22)
    # Half-way: a panel of the drag in progress (a second drag continues it).
    down, last = rig.drag(start, moves[:11], 40, 'cloth', hold_steps=400)
    mid = rig.panel('fig1_b_dragging')
    panels.insert(1, mid)
    if [k for k, g in enumerate(rig.flags(rig.now(), 'grabbed')) if g]:
        raise AssertionError('a node is still grabbed after MOUSE_UP')
    first = xyz(down.mouse_point)
    d_pick = np.linalg.norm(rig.pos(rig.now(), LOWER_RIGHT) - pointer_point(down, last))
    log('fig1: first drag picked, node %d is %.2e m from the pointer' % (LOWER_RIGHT, d_pick))
    down, last = rig.drag(moves[10], moves[11:], 40, 'cloth', hold_steps=1500,
                          before_up=at_pointer)
    if checks['grabbed'] != [LOWER_RIGHT]:
        raise AssertionError('grabbed %s, not the lower right node %d (the one nearest the '
                             'pointer on the screen)' % (checks['grabbed'], LOWER_RIGHT))
    err = np.linalg.norm(checks['node'] - checks['pointer'])
    moved = np.linalg.norm(checks['node'] - first)
    log('fig1: node %d at %s, the pointer at %s (%.2e m apart), %.2f m from the first click'
        % (LOWER_RIGHT, checks['node'], checks['pointer'], err, moved))
    if err > 1e-9:
        raise AssertionError('the dragged node is %.3g m from the pointer (want 0)' % err)
    if moved < 0.6:
        raise AssertionError('the node was dragged only %.2f m (want far: > 0.6 m)' % moved)
    return panels


def fig3(rig, log):
    """After Fig. 1: three more nodes pinned with the menu, then moved by their handles."""
    rig.step(4000)  # released, the cloth swings back
    st = rig.now()
    extra = [19 * CLOTH_COLS, LOWER_RIGHT, 10 * CLOTH_COLS + 9]  # lower left, right, middle
    rig.before_flags = rig.flags(st, 'pinned')
    for n in extra:
        rig.menu(rig.pixel(n), PIN_HERE, n)
    panels = [rig.panel('fig3_a_three_pinned')]
    moves = {extra[0]: (-170, -150), extra[1]: (170, -150), extra[2]: (0, 120)}
    final = {}
    for k, n in enumerate(extra):
        # The pin's handle, or the cloth around it: pressed on a pinned node, a drag moves the
        # pin (src/ros/interaction.cpp); either way the node ends where the pointer let go.
        handle = 'cloth/pin/%d' % n
        start = rig.pixel(n)
        since = rig.fb.mark()
        down, last = rig.drag(start, line(start, moves[n], 10), 60, (handle, 'cloth'),
                              hold_steps=10)
        if down.marker_name == handle:
            up = rig.fb.wait(since, MOUSE_UP, 3.0, handle)
            if up is None:
                raise AssertionError('rviz sent no MOUSE_UP on the handle %s' % handle)
            final[n] = xyz(up.pose.position)
        else:
            final[n] = pointer_point(down, last)
        log('fig3: pin %d moved with %s' % (n, down.marker_name))
        if k == 1:
            rig.step(1500)
            panels.append(rig.panel('fig3_b_two_moved'))
    rig.step(3000)
    panels.append(rig.panel('fig3_c_three_moved'))
    st = rig.now()
    pinned = [k for k, p in enumerate(rig.flags(st, 'pinned')) if p]
    if pinned != sorted([0, 19] + extra):
        raise AssertionError('pinned nodes %s, want %s' % (pinned, sorted([0, 19] + extra)))
    for n in extra:
        err = np.linalg.norm(rig.pos(st, n) - final[n])
        log('fig3: pin %d at %s, %.2e m from its handle' % (n, rig.pos(st, n), err))
        if err > 1e-9:
            raise AssertionError('pinned node %d is %.3g m from where its handle was let go'
                                 % (n, err))
    return panels


def cloth_springs_touching(cut, rows=20, cols=20):
    """Springs of config/cloth.yaml (edges and both cell diagonals) with an end in `cut`."""
    springs = []
    for r in range(rows):
        for c in range(cols):
            a = r * cols + c
            if c + 1 < cols:
                springs.append((a, a + 1))
            if r + 1 < rows:
                springs.append((a, a + cols))
            if r + 1 < rows and c + 1 < cols:
                springs.append((a, a + cols + 1))
                springs.append((a + 1, a + cols))
    return sum(1 for i, j in springs if i in cut or j in cut)


def fig4_cloth(rig, log):
    st0 = hang(rig)
    panels = [rig.panel('fig4_a_cloth_hanging')]
    # An L of nodes around the bottom right 4 x 4 corner: row 15 and column 15 below it.
    cut = [15 * CLOTH_COLS + c for c in range(15, 20)] + [r * CLOTH_COLS + 15
                                                           for r in range(16, 20)]
    corner = [r * CLOTH_COLS + c for r in range(16, 20) for c in range(16, 20)]
    rig.before_flags = rig.flags(st0, 'alive')
    for n in cut:
        rig.menu(rig.pixel(n), CUT_HERE, n)
    st1 = rig.now()
    panels.append(rig.panel('fig4_b_cloth_cut'))
    rig.step(1200)
    st2 = rig.now()
    panels.append(rig.panel('fig4_c_cloth_piece_falls'))
    dead = [k for k, a in enumerate(rig.flags(st2, 'alive')) if not a]
    if dead != sorted(cut):
        raise AssertionError('cut nodes %s, want %s' % (dead, sorted(cut)))
    removed = st0.live_springs - st2.live_springs
    want = cloth_springs_touching(set(cut))
    if removed != want:
        raise AssertionError('%d springs removed, want the %d touching the cut nodes'
                             % (removed, want))
    fall = min(rig.pos(st1, n)[2] - rig.pos(st2, n)[2] for n in corner)
    rest = max(abs(rig.pos(st1, n)[2] - rig.pos(st2, n)[2]) for n in (0, 19, 200, 210))
    log('fig4 cloth: %d springs removed; the corner fell at least %.3f m in 1.2 s' %
        (removed, fall))
    if fall < 0.5 * (9.81 * 1.2 ** 2 / 2):  # at least half a free fall of 1.2 s
        raise AssertionError('the cut corner fell only %.3f m in 1.2 s: not free' % fall)
    if rest > 0.5 * fall:
        raise AssertionError('the rest of the cloth moved as much as the piece (%.3f m)' % rest)
    return panels


def cube_index(i, j, k, n=4):
    return (k * (n + 1) + j) * (n + 1) + i


def centre(rig, st):
    return np.mean([rig.pos(st, n) for n in range(rig.count)], axis=0)


def fig2(rig, log):
    rig.reset()
    st0 = rig.now()
    c0 = centre(rig, st0)
    panels = [rig.panel('fig2_a_cube')]
    node = cube_index(4, 0, 4)  # the corner nearest the camera
    start = rig.pixel(node, st0)
    strains = rig.strains = []  # after every ~step of the run

    def hold(_down, _last):
        panels.append(rig.panel('fig2_c_dragged_up'))

    # Left, then up: slow mouse moves (12 px per 0.1 s simulated), the cube trailing its corner.
    leg1 = line(start, (-260, 20), 22)
    rig.drag(start, leg1, 100, 'cube', hold_steps=200)
    panels.append(rig.panel('fig2_b_dragged_left'))
    leg2 = line(leg1[-1], (40, -230), 20)
    n_moves = len(leg1) + len(leg2)
    rig.drag(leg1[-1], leg2, 100, 'cube', hold_steps=1500, before_up=hold)
    for _ in range(4):
        rig.step(250)
    rig.strains = None
    st = rig.now()
    panels.append(rig.panel('fig2_d_let_go'))
    moved = np.linalg.norm(centre(rig, st) - c0)
    log('fig2: %d mouse moves; centre of mass moved %.3f m (cube 0.4 m); strain at most %.3f '
        'in %d samples, at the end %.3f' % (n_moves, moved, max(strains), len(strains),
                                             strains[-1]))
    if any(rig.flags(st, 'pinned')):
        raise AssertionError('the free cube has pinned nodes')
    if moved < 0.4:
        raise AssertionError('the centre of mass moved %.3f m, not more than the cube (0.4 m)'
                             % moved)
    if max(strains) > 0.5 or strains[-1] > 0.05:
        raise AssertionError('strain %.3f during, %.3f after: not a rigid-body motion'
                             % (max(strains), strains[-1]))
    return panels


def cube_springs_touching(cut, n=4):
    """Springs of config/cube.yaml (edges, face and space diagonals) with an end in `cut`."""
    springs = set()  # every pair of a cell's corners, once
    for k in range(n):
        for j in range(n):
            for i in range(n):
                corners = [(i + a, j + b, k + c) for a in (0, 1) for b in (0, 1) for c in (0, 1)]
                for p in corners:
                    for q in corners:
                        if p < q:
                            springs.add((cube_index(*p), cube_index(*q)))
    return sum(1 for a, b in springs if a in cut or b in cut)


def fig4_cube(rig, log):
    """The cube's top front edge, 5 nodes, cut off: the 15 nodes around it (3 of them inside
    the cube, reached through the hole the others leave: the paper's pick takes the node on the
    pointer's ray) cut with the menu, then the edge, a piece of its own, dragged away."""
    rig.reset()
    st0 = rig.now()
    edge = [cube_index(i, 0, 4) for i in range(5)]
    cut = [cube_index(i, j, k) for i in range(5) for j in (0, 1) for k in (3, 4)
           if (j, k) != (0, 4)]
    inner = [cube_index(i, 1, 3) for i in (1, 2, 3)]
    rig.before_flags = rig.flags(st0, 'alive')
    for n in [c for c in cut if c not in inner] + inner:
        rig.menu(rig.pixel(n, st0), CUT_HERE, n)
    panels = [rig.panel('fig4_d_cube_cut')]
    st1 = rig.now()
    removed = st0.live_springs - st1.live_springs
    want = cube_springs_touching(set(cut))
    if removed != want:
        raise AssertionError('%d springs removed, want the %d touching the cut nodes'
                             % (removed, want))
    # Dragged by its end, the edge follows as a chain; the cube stays where it was.
    start = rig.pixel(edge[-1], st1)
    rig.drag(start, line(start, (170, -110), 10), 60, 'cube', hold_steps=400)
    st2 = rig.now()
    panels.append(rig.panel('fig4_e_cube_edge_away'))
    others = [n for n in range(rig.count) if n not in edge and rig.flags(st2, 'alive')[n]]
    shift = max(np.linalg.norm(rig.pos(st2, n) - rig.pos(st1, n)) for n in others)
    moved = [np.linalg.norm(rig.pos(st2, n) - rig.pos(st1, n)) for n in edge]
    log('fig4 cube: %d springs removed; the edge\'s nodes moved %s m, the rest at most %.2e m'
        % (removed, ', '.join('%.3f' % m for m in moved), shift))
    if moved[-1] < 0.2 or min(moved) < 0.01:
        raise AssertionError('the cut edge did not come away as one piece (moved %s m)' % moved)
    if shift > 1e-9:
        raise AssertionError('the rest of the cube moved %.3g m with the cut edge' % shift)
    return panels


def montage(panels, path, tile):
    """Panels side by side (tile 'Nx1', or rows of 3: '3x'), each 360 px wide, then 48 colours
    without dithering in a palette PNG: a figure of a few tens of KB. No metadata (-strip): the
    same panels give the same file."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    full = path + '.full.png'
    subprocess.run([MONTAGE] + panels + ['-tile', tile, '-geometry', '360x+3+3',
                                         '-background', '#202020', full], check=True, timeout=60)
    subprocess.run([hr.CONVERT, full, '-strip', '+dither', '-colors', '48', '-define',
                    'png:compression-level=9', 'PNG8:' + path], check=True, timeout=60)
    os.remove(full)
    return path


def main(argv):
    args = [a for a in argv[1:] if not a.startswith('--figures')]
    figures = None
    for k, a in enumerate(argv):
        if a.startswith('--figures='):
            figures = a.split('=', 1)[1]
        elif a == '--figures' and k + 1 < len(argv):
            figures = argv[k + 1]
            args.remove(figures)
    if len(args) != 1:
        print('usage: paper_figures.py OUTDIR [--figures DIR]')
        return 2
    out = os.path.abspath(args[0])
    art = os.path.join(out, 'paper-figures')
    os.makedirs(art, exist_ok=True)
    t_start = time.time()
    cases = []
    panels = {}

    def log(msg):
        print('[figures %5.1fs] %s' % (time.time() - t_start, msg), flush=True)

    def case(name, fn, *fargs):
        t0 = time.time()
        try:
            if time.time() - t_start > TOTAL_BUDGET_S:
                raise RuntimeError('time budget of %.0f s used up' % TOTAL_BUDGET_S)
            panels[name] = fn(*fargs)
            cases.append((name, time.time() - t0, None))
            log('PASS %s (%.0f s)' % (name, time.time() - t0))
        except Exception as exc:
            cases.append((name, time.time() - t0, '%s: %s\n%s' % (
                type(exc).__name__, exc, traceback.format_exc())))
            log('FAIL %s: %s' % (name, exc))

    s = hr.Session(workdir=art, log=log)
    config = os.path.join(ROOT, 'config')
    try:
        s.start_xvfb()
        s.start_roscore()
        rig = Rig(s, 'cloth.launch', os.path.join(config, 'paper_cloth.rviz'), 'cloth', log)
        case('fig1_lower_right_node_dragged_to_the_pointer', fig1, rig, log)
        case('fig3_three_more_pins_moved_by_their_handles', fig3, rig, log)
        case('fig4_cloth_cut_corner_falls_free', fig4_cloth, rig, log)
        rig.close()
        rig = Rig(s, 'cube.launch', os.path.join(config, 'paper_cube.rviz'), 'cube', log)
        case('fig2_free_cube_dragged_into_rigid_motion', fig2, rig, log)
        case('fig4_cube_cut_edge_is_free', fig4_cube, rig, log)
        rig.close()
    except Exception as exc:  # the session itself failed: one case says why
        cases.append(('session', time.time() - t_start, '%s: %s\n%s' % (
            type(exc).__name__, exc, traceback.format_exc())))
        log('FAIL session: %s' % exc)
    finally:
        s.stop()
    if figures:
        names = {'fig1': ['fig1_lower_right_node_dragged_to_the_pointer'],
                 'fig2': ['fig2_free_cube_dragged_into_rigid_motion'],
                 'fig3': ['fig3_three_more_pins_moved_by_their_handles'],
                 'fig4': ['fig4_cloth_cut_corner_falls_free', 'fig4_cube_cut_edge_is_free']}
        for fig, keys in names.items():
            if not all(k in panels for k in keys):
                log('%s not written: its run failed' % fig)
                continue
            pics = [p for k in keys for p in panels[k]]
            tile = '3x' if len(pics) > 4 else '%dx1' % len(pics)
            montage(pics, os.path.join(figures, fig + '.png'), tile)
            log('wrote %s' % os.path.join(figures, fig + '.png'))
    log('%.0f s in all' % (time.time() - t_start))
    return hr.report_cases(os.path.join(out, 'paper-figures.xml'), 'paper_figures', cases)


if __name__ == '__main__':
    sys.exit(main(sys.argv))
