#!/usr/bin/python3
"""The install space works on its own: `catkin_make install` into .ws/install, then, in an
environment that sources only .ws/install/setup.bash (not the devel space, not the checkout),
the package is found there, its launch file starts the node from there with the shipped scene,
the node answers a service and publishes its state, the batch runner and the sweep run the
installed scenes, and the messages, services, scenes, meshes and rviz configs are all there; no
text file there names the checkout (but for the install space's own prefix). One JUnit case per
check:

    test/install/test_install_space.py OUTDIR

Writes OUTDIR/install-space.xml. Uses its own ROS master on port 11399 and ROS_HOME in OUTDIR.
"""
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, 'scripts', 'lib'))
from install_space import (INSTALL, SHARE, Cases, catkin_make_install,  # noqa: E402
                           clean_env, shell)

PORT = 11399


def refers_to_checkout():
    """None if no text file of the install space names a path of the checkout other than the
    workspace's prefixes (the install space's own, which catkin writes into its setup and CMake
    files, and the devel space, which it chains after it): then nothing there reads the sources."""
    found = []
    for dirpath, _, files in os.walk(INSTALL):
        for name in files:
            path = os.path.join(dirpath, name)
            try:
                with open(path, 'rb') as f:
                    data = f.read()
            except OSError:
                continue
            if b'\0' in data[:4096]:
                continue  # a binary: its RUNPATH is checked by where the node runs from
            text = data.decode('utf-8', 'replace').replace(INSTALL, '').replace(
                os.path.join(ROOT, '.ws', 'devel'), '')
            if ROOT in text:
                found.append(os.path.relpath(path, INSTALL))
    return 'these refer to the checkout: ' + ', '.join(sorted(found)[:10]) if found else None


def main():
    out = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else ''
    if not out:
        print('usage: test/install/test_install_space.py OUTDIR')
        return 2
    os.makedirs(out, exist_ok=True)
    cases = Cases()
    case = cases.add
    xml = os.path.join(out, 'install-space.xml')

    t0 = time.time()
    log = os.path.join(out, 'install-space-build.log')
    rc = catkin_make_install(log)
    case('catkin_make_install', None if rc == 0 else 'catkin_make install failed (%s)' % log, t0)
    if rc != 0:
        return cases.report(xml, 'install_space')

    t0 = time.time()
    wanted = ['package.xml', 'launch/cloth.launch', 'launch/cube.launch', 'config/cloth.yaml',
              'config/cube.yaml', 'config/tissue_block.yaml', 'config/meshes/tissue_block.node',
              'config/meshes/tissue_block.ele', 'config/cloth.rviz', 'config/cube.rviz',
              'msg/Event.msg', 'srv/Pin.srv']
    missing = [w for w in wanted if not os.path.exists(os.path.join(SHARE, w))]
    wanted.append('config/sweeps/cloth_stiffness.yaml')
    for exe in ('mass_spring_node', 'mass_spring_run', 'mass_spring_sweep'):
        if not os.access(os.path.join(INSTALL, 'lib', 'mass_spring_sim', exe), os.X_OK):
            missing.append('lib/mass_spring_sim/' + exe)
    case('files_installed', 'missing in .ws/install: ' + ', '.join(missing) if missing else None,
         t0)

    t0 = time.time()
    case('nothing_refers_to_the_checkout', refers_to_checkout(), t0)

    cenv = clean_env(os.path.join(out, 'install-space-home'), PORT)
    t0 = time.time()
    rc, text = shell('rosrun mass_spring_sim mass_spring_run '
                     '"$(rospack find mass_spring_sim)/config/cloth.yaml" '
                     '--duration 0.1 --quiet', cenv)
    case('batch_runner_from_install', None if rc == 0 and '"nodes": 400' in text
         else 'the installed batch runner on the installed cloth: exit %d: %s'
         % (rc, text.strip()[-300:]), t0)
    t0 = time.time()
    sweep_out = os.path.join(out, 'install-space-sweep')
    rc, text = shell('rosrun mass_spring_sim mass_spring_sweep --quiet -j 2 --out %s '
                     '"$(rospack find mass_spring_sim)/config/sweeps/cloth_stiffness.yaml"'
                     % sweep_out, cenv, timeout=120)
    rows = 0
    if os.path.exists(os.path.join(sweep_out, 'results.csv')):
        with open(os.path.join(sweep_out, 'results.csv')) as f:
            rows = sum(1 for line in f if ',ok,' in line)
    case('sweep_from_install', None if rc == 0 and rows == 9
         else 'the installed sweep of the installed example: exit %d, %d runs ok of 9: %s'
         % (rc, rows, text.strip()[-300:]), t0)

    t0 = time.time()
    rc, text = shell('rospack find mass_spring_sim', cenv)
    found = text.strip().splitlines()[-1] if text.strip() else ''
    case('package_found_in_install',
         None if rc == 0 and os.path.realpath(found) == os.path.realpath(SHARE)
         else 'rospack find mass_spring_sim gave %r, not %s' % (text.strip()[-300:], SHARE), t0)

    t0 = time.time()
    rc, text = shell('/usr/bin/python3 -c "import mass_spring_sim.msg as m, mass_spring_sim.srv '
                     'as s; print(m.__file__); print(m.Event, s.Pin)"', cenv)
    case('python_messages_from_install',
         None if rc == 0 and text.startswith(INSTALL) else 'the messages do not import from '
         '.ws/install: ' + text.strip()[-300:], t0)

    t0 = time.time()
    rc, text = shell('''
roscore -p %d > "$ROS_HOME/roscore.log" 2>&1 &
core=$!
for i in $(seq 1 60); do rostopic list > /dev/null 2>&1 && break; sleep 0.25; done
roslaunch mass_spring_sim cloth.launch rviz:=false > "$ROS_HOME/launch.log" 2>&1 &
launch=$!
for i in $(seq 1 80); do rosservice list 2>/dev/null | grep -q /mass_spring_node/nearest_node && break; sleep 0.25; done
pid=$(pidof mass_spring_node)
echo "exe: $(readlink -f /proc/${pid%% *}/exe)"
rosservice call /mass_spring_node/nearest_node "{point: {x: 0.0, y: 0.0, z: 1.0}}"
timeout 10 rostopic echo -n 1 /mass_spring_node/state/header/seq
kill -INT $launch; wait $launch
kill -INT $core; wait $core
''' % PORT, cenv, timeout=120)
    exe = [l for l in text.splitlines() if l.startswith('exe: ')]
    problems = []
    if not exe or not exe[0][5:].startswith(os.path.realpath(INSTALL)):
        problems.append('the node did not run from .ws/install (%s)' % (exe[0] if exe else 'none'))
    if 'success: True' not in text or 'body: "cloth"' not in text:
        problems.append('~nearest_node did not answer with the shipped cloth')
    if '---' not in text:
        problems.append('no ~state message within 10 s')
    if problems:
        problems.append('output:\n' + text[-1500:])
    case('launch_from_install_serves_and_publishes', '\n'.join(problems) or None, t0)
    return cases.report(xml, 'install_space')


if __name__ == '__main__':
    sys.exit(main())
