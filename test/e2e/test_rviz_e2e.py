#!/usr/bin/python3
"""End to end, as a person would: the node and the real rviz (shipped launch file and config)
under Xvfb; the cloth must be drawn; a drag with the real mouse (xdotool, rviz's Interact tool)
must move the node nearest the click; the right-click menu's "Pin here" must pin a node.

    test/e2e/test_rviz_e2e.py OUTDIR        (or MSS_E2E_RESULTS=OUTDIR)

Writes OUTDIR/e2e-rviz.xml (JUnit, one test case per check) and the screenshots and logs to
OUTDIR/e2e-rviz/. Needs the workspace in the environment (run_e2e.sh sources it).

Deterministic: the node starts paused (~start_paused), so the cloth lies flat where the scene puts
it and moves only when the test calls ~step; the grabbed node is compared against ~nearest_node
of the 3-D point rviz reports with MOUSE_DOWN. The drag is tried twice before it counts as failed.
"""
import os
import sys
import threading
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', '..', 'scripts'))
import headless_rviz as hr  # noqa: E402

NODE = '/mass_spring_node'
BODY = 'cloth'
TOTAL_BUDGET_S = 170.0  # the whole test, start to stop, stays under 3 minutes


class Feedback(object):
    """Every InteractiveMarkerFeedback rviz sends to the node's server."""

    def __init__(self, rospy, msg_type):
        self.lock = threading.Lock()
        self.msgs = []
        self.sub = rospy.Subscriber(NODE + '/interaction/feedback', msg_type, self._cb,
                                    queue_size=100)

    def _cb(self, m):
        with self.lock:
            self.msgs.append(m)

    def mark(self):
        with self.lock:
            return len(self.msgs)

    def wait(self, since, event_type, timeout_s, marker=BODY):
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            with self.lock:
                for m in self.msgs[since:]:
                    if m.event_type == event_type and m.marker_name == marker:
                        return m
            time.sleep(0.05)
        return None


class LatestState(object):
    def __init__(self, rospy, msg_type):
        self.lock = threading.Lock()
        self.msg = None
        self.count = 0
        self.sub = rospy.Subscriber(NODE + '/state', msg_type, self._cb, queue_size=2)

    def _cb(self, m):
        with self.lock:
            self.msg = m
            self.count += 1

    def next(self, timeout_s=5.0):
        """A state received after this call."""
        with self.lock:
            start = self.count
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            with self.lock:
                if self.count > start:
                    return self.msg
            time.sleep(0.02)
        raise RuntimeError('no ~state within %.0f s' % timeout_s)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.environ.get('MSS_E2E_RESULTS', '')
    if not out:
        print('usage: test_rviz_e2e.py OUTDIR (or MSS_E2E_RESULTS=OUTDIR)')
        return 2
    out = os.path.abspath(out)
    art = os.path.join(out, 'e2e-rviz')
    os.makedirs(art, exist_ok=True)
    t_start = time.time()
    cases = []
    ctx = {}

    def log(msg):
        print('[e2e %5.1fs] %s' % (time.time() - t_start, msg), flush=True)

    def check(name, fn):
        """Runs one check; a check that needs an earlier one's result fails with its reason."""
        t0 = time.time()
        try:
            if time.time() - t_start > TOTAL_BUDGET_S:
                raise RuntimeError('time budget of %.0f s used up before this check' % TOTAL_BUDGET_S)
            fn()
            cases.append((name, time.time() - t0, None))
            log('PASS %s' % name)
            return True
        except Exception as exc:  # a failed check, reported with its reason
            detail = '%s: %s\n%s' % (type(exc).__name__, exc, traceback.format_exc())
            cases.append((name, time.time() - t0, detail))
            log('FAIL %s: %s' % (name, exc))
            return False
        except BaseException as exc:  # interrupted (SIGTERM, Ctrl-C): counted, then passed on
            cases.append((name, time.time() - t0, 'interrupted: %r' % exc))
            raise

    s = hr.Session(workdir=art, log=log)
    try:
        run_checks(s, check, ctx, art, log)
    finally:
        s.stop()
        path = os.path.join(out, 'e2e-rviz.xml')
        hr.write_junit(path, 'e2e_rviz', cases)
        failed = sum(1 for c in cases if c[2] is not None)
        log('%d passed, %d failed; results in %s (screenshots, logs: %s)' % (
            len(cases) - failed, failed, path, art))
    return 1 if any(c[2] is not None for c in cases) else 0


def run_checks(s, check, ctx, art, log):
    def start():
        s.start_xvfb()
        s.start_roscore()
        # Private parameters set before the launch survive it (the launch file sets others).
        import rospy
        rospy.set_param(NODE + '/start_paused', True)
        s.roslaunch('cloth.launch')
        if not s.wait_nodes([NODE, '/rviz'], timeout_s=60.0):
            raise RuntimeError('the node and rviz are not both in the node list after 60 s')
        from mass_spring_sim.msg import State
        from visualization_msgs.msg import InteractiveMarkerFeedback
        from mass_spring_sim import srv
        rospy.init_node('mss_e2e', anonymous=True, disable_signals=True)
        ctx['rospy'] = rospy
        ctx['srv'] = srv
        ctx['fb'] = Feedback(rospy, InteractiveMarkerFeedback)
        ctx['state'] = LatestState(rospy, State)
        for name in ('step', 'nearest_node'):
            rospy.wait_for_service(NODE + '/' + name, timeout=20.0)
        ctx['step'] = rospy.ServiceProxy(NODE + '/step', srv.Step)
        ctx['nearest'] = rospy.ServiceProxy(NODE + '/nearest_node', srv.NearestNode)
        st = ctx['state'].next(10.0)
        if not st.paused:
            raise RuntimeError('the node is not paused (~start_paused was not read)')
        time.sleep(4.0)  # rviz's first frames (software rendering)

    if not check('startup_node_and_rviz', start):
        return

    def cloth_drawn():
        deadline = time.time() + 20.0
        while True:
            img = s.screenshot(os.path.join(art, 'shot1_initial.png'))
            mask = hr.surface_mask(img)
            n = int(mask.sum())
            p = hr.interior_point(mask)
            if n >= 3000 and p is not None:
                break
            if time.time() > deadline:
                raise AssertionError('only %d pixels of the surface colour on screen (want >= 3000)'
                                     ' - see shot1_initial.png' % n)
            time.sleep(1.0)
        ys, xs = hr.dense_mask(mask).nonzero()
        ctx['img1'] = img
        ctx['mask1'] = mask
        ctx['box'] = (xs.min(), ys.min(), xs.max(), ys.max())
        b = ctx['box']
        log('surface: %d pixels, cloth in x %d..%d, y %d..%d' % (n, b[0], b[2], b[1], b[3]))

    if not check('cloth_drawn', cloth_drawn):
        return

    def drag_nearest():
        fb, state = ctx['fb'], ctx['state']
        mask = ctx['mask1']
        start_px = hr.interior_point(mask)
        before = state.next()
        last_error = None
        for attempt in (1, 2):
            since = fb.mark()
            end_px = (start_px[0] + 40, start_px[1] - 110)  # up and to the right on screen
            stepped = {}

            def step_while_held():
                # The grab is applied between steps: step while the button is still down so the
                # node follows the prescribed target (then MOUSE_UP releases it).
                time.sleep(0.3)  # the last POSE_UPDATE reaches the node
                # Paused, nothing has moved yet: the node nearest the click point now is the
                # node nearest it at MOUSE_DOWN.
                down = fb.wait(since, 4, 2.0)
                if down is not None and down.mouse_point_valid:
                    stepped['near'] = ctx['nearest'](point=down.mouse_point)
                r = ctx['step'](steps=50)  # 0.05 s: the cloth barely falls
                stepped['r'] = r
                stepped['grabbed'] = state.next()

            s.drag(start_px, end_px, during=step_while_held)
            down = fb.wait(since, 4, 3.0)  # MOUSE_DOWN
            up = fb.wait(since, 5, 3.0)  # MOUSE_UP
            try:
                if down is None or up is None:
                    raise AssertionError('rviz sent no MOUSE_DOWN / MOUSE_UP on the cloth '
                                         '(attempt %d)' % attempt)
                if not down.mouse_point_valid:
                    raise AssertionError('MOUSE_DOWN without a 3-D point')
                near = stepped.get('near')
                if near is None or not near.success or near.body != BODY:
                    raise AssertionError('~nearest_node failed: %s' % (near and near.message))
                st = stepped['grabbed']
                first = st.body_first_node[list(st.body_names).index(BODY)]
                grabbed = [i - first for i, g in enumerate(st.grabbed) if g]
                if grabbed != [near.node]:
                    raise AssertionError('grabbed nodes %s, the node nearest the click is %d'
                                         % (grabbed, near.node))
                ctx['drag'] = (near.node, first, before, st, start_px, end_px)
                log('drag attempt %d: node %d grabbed at %.3f %.3f %.3f' % (
                    attempt, near.node, down.mouse_point.x, down.mouse_point.y,
                    down.mouse_point.z))
                return
            except AssertionError as exc:
                last_error = exc
                log('drag attempt %d failed: %s' % (attempt, exc))
                time.sleep(1.0)
        raise last_error

    if check('drag_grabs_nearest_node', drag_nearest):
        def moved():
            node, first, before, during, _a, _b = ctx['drag']
            p0 = before.positions[first + node]
            p1 = during.positions[first + node]
            d = ((p1.x - p0.x) ** 2 + (p1.y - p0.y) ** 2 + (p1.z - p0.z) ** 2) ** 0.5
            log('node %d moved %.3f m (dz %.3f m)' % (node, d, p1.z - p0.z))
            if d < 0.05:
                raise AssertionError('node %d moved only %.4f m with a 110 px drag' % (node, d))
            # The mouse went up the screen; the camera looks down at 0.45 rad: up is +z.
            if p1.z - p0.z < 0.03:
                raise AssertionError('node %d did not rise with an upward drag (dz %.4f m)'
                                     % (node, p1.z - p0.z))
            # MOUSE_UP queues a release; it is applied at the node's next loop iteration.
            deadline = time.time() + 5.0
            while any(ctx['state'].next().grabbed):
                if time.time() > deadline:
                    raise AssertionError('a node is still grabbed 5 s after MOUSE_UP')

        check('drag_moves_nearest_node', moved)

        def differs():
            time.sleep(1.5)  # rviz draws the moved cloth
            img2 = s.screenshot(os.path.join(art, 'shot2_dragged.png'))
            _n, _f, _b, _d, (x0, y0), (x1, y1) = ctx['drag']
            xa, xb = max(min(x0, x1) - 60, 0), min(max(x0, x1) + 60, img2.shape[1])
            ya, yb = max(min(y0, y1) - 60, 0), min(max(y0, y1) + 60, img2.shape[0])
            a = ctx['img1'][ya:yb, xa:xb].astype(int)
            b = img2[ya:yb, xa:xb].astype(int)
            changed = int((abs(a - b).sum(axis=2) > 60).sum())
            log('%d pixels changed around the drag' % changed)
            if changed < 500:
                raise AssertionError('only %d pixels changed around the drag (want >= 500)'
                                     % changed)

        check('screenshot_differs_after_drag', differs)

    def menu_pin():
        fb, state = ctx['fb'], ctx['state']
        time.sleep(1.0)
        img = s.screenshot(os.path.join(art, 'shot3_before_menu.png'))
        mask = hr.dense_mask(hr.surface_mask(img))
        # A point of the cloth away from the dragged one: the surface pixel nearest a quarter
        # of the way from the box's left edge, at mid height.
        ys, xs = mask.nonzero()
        tx = xs.min() + 0.3 * (xs.max() - xs.min())
        ty = ys.min() + 0.5 * (ys.max() - ys.min())
        k = ((xs - tx) ** 2 + (ys - ty) ** 2).argmin()
        x, y = int(xs[k]), int(ys[k])
        st0 = state.next()
        first0 = st0.body_first_node[list(st0.body_names).index(BODY)]
        was_pinned = list(st0.pinned[first0:first0 + st0.body_node_count[0]])
        last_error = None
        for attempt in (1, 2):
            since = fb.mark()
            s.xdotool('mousemove', x + 2, y + 2)
            time.sleep(0.3)
            s.xdotool('mousemove', x, y)
            time.sleep(0.3)
            s.xdotool('click', 3)
            time.sleep(1.0)
            s.screenshot(os.path.join(art, 'shot4_menu.png'))
            # Qt's popup has the keyboard: Down highlights the first entry ("Pin here").
            s.xdotool('key', 'Down')
            time.sleep(0.3)
            s.xdotool('key', 'Return')
            sel = fb.wait(since, 2, 3.0)  # MENU_SELECT
            try:
                if sel is None:
                    raise AssertionError('rviz sent no MENU_SELECT (attempt %d)' % attempt)
                if not sel.mouse_point_valid:
                    raise AssertionError('MENU_SELECT without a 3-D point')
                near = ctx['nearest'](point=sel.mouse_point)
                if was_pinned[near.node]:
                    raise AssertionError('node %d was pinned before the menu' % near.node)
                deadline = time.time() + 5.0
                while True:
                    st = state.next()
                    first = st.body_first_node[list(st.body_names).index(BODY)]
                    if st.pinned[first + near.node]:
                        break
                    if time.time() > deadline:
                        raise AssertionError('node %d (nearest the menu click) is not pinned'
                                             % near.node)
                log('menu attempt %d: node %d pinned' % (attempt, near.node))
                s.screenshot(os.path.join(art, 'shot5_pinned.png'))
                return
            except AssertionError as exc:
                last_error = exc
                s.xdotool('key', 'Escape')
                log('menu attempt %d failed: %s' % (attempt, exc))
                time.sleep(1.0)
        raise last_error

    check('menu_pin_here_pins_node', menu_pin)


if __name__ == '__main__':
    sys.exit(main())
