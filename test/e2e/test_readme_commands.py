#!/usr/bin/python3
"""Every command in README.md's ```sh blocks names things that exist: one test case per command.

    test/e2e/test_readme_commands.py OUTDIR        (or MSS_E2E_RESULTS=OUTDIR)

Writes OUTDIR/readme-commands.xml (JUnit). No ROS master, no build needed: it checks the checkout.
What is checked, per command (comments and `\\` continuations handled, `$(rospack find
mass_spring_sim)` read as the checkout):
  - scripts/X, test/X: exist and are executable;
  - .ws/devel/lib/mass_spring_sim/X: X is a target of add_executable() in CMakeLists.txt or
    cmake/*.cmake;
  - roslaunch mass_spring_sim F: launch/F exists and declares every `name:=` argument given;
  - rviz -d F, and any argument that is a path inside the checkout (config/..., launch/...): exists;
  - rosservice call /mass_spring_node/S "{...}": srv/<S in CamelCase>.srv exists and has every
    top-level field of the request;
  - any other program (rosbag, rviz, ...): on PATH, unless it is a shell builtin.
One more case runs `rosrun mass_spring_sim mass_spring_run --help` (this one needs the build and
.ws/devel/setup.bash sourced, as scripts/test.sh has it): it must print no find loop.
"""
import os
import re
import shlex
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, '..', '..'))
sys.path.insert(0, os.path.join(ROOT, 'scripts'))
import headless_rviz as hr  # noqa: E402  (report_cases only)

BUILTINS = {'source', '.', 'export', 'cd', 'echo', 'set', 'unset'}
PKG = 'mass_spring_sim'
DEVEL_LIB = '.ws/devel/lib/%s/' % PKG


def sh_commands(readme_text):
    """(line number, command) for each command of the ```sh blocks, comments removed and
    continuation lines joined."""
    out = []
    in_sh = False
    pending, pending_line = '', 0
    for no, line in enumerate(readme_text.splitlines(), 1):
        stripped = line.strip()
        if stripped.startswith('```'):
            in_sh = (not in_sh) and stripped[3:].strip() in ('sh', 'bash', 'shell')
            if not in_sh and pending:
                out.append((pending_line, pending))
                pending = ''
            continue
        if not in_sh:
            continue
        code = strip_comment(line).rstrip()
        if not code.strip() and not pending:
            continue
        if not pending:
            pending_line = no
        if code.endswith('\\'):
            pending += code[:-1] + ' '
            continue
        pending += code
        if pending.strip():
            out.append((pending_line, pending.strip()))
        pending = ''
    return out


def strip_comment(line):
    """The line without a trailing `# comment` (a # outside quotes, at the start or after a space)."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in '"\'':
            quote = ch
        elif ch == '#' and (i == 0 or line[i - 1].isspace()):
            return line[:i]
    return line


def executables():
    names = set()
    files = [os.path.join(ROOT, 'CMakeLists.txt')]
    cmake_dir = os.path.join(ROOT, 'cmake')
    if os.path.isdir(cmake_dir):
        files += [os.path.join(cmake_dir, f) for f in sorted(os.listdir(cmake_dir))
                  if f.endswith('.cmake')]
    for f in files:
        with open(f) as fh:
            names.update(re.findall(r'add_executable\(\s*([A-Za-z0-9_\-]+)', fh.read()))
    return names


def launch_args(path):
    with open(path) as fh:
        return set(re.findall(r'<arg\s+name="([^"]+)"', fh.read()))


def srv_request_fields(path):
    fields = set()
    with open(path) as fh:
        for line in fh:
            line = line.split('#', 1)[0].strip()
            if line == '---':
                break
            parts = line.split()
            if len(parts) >= 2:
                fields.add(parts[1].split('=', 1)[0])
    return fields


def top_level_keys(yaml_flow):
    """Keys at depth one of a YAML flow mapping such as {body: cloth, nodes: [1], p: {x: 0}}."""
    keys, depth, token = [], 0, ''
    for ch in yaml_flow.strip():
        if ch in '{[':
            depth += 1
            if depth == 1:
                token = ''
                continue
        elif ch in '}]':
            depth -= 1
        if depth == 1:
            if ch == ',':
                token = ''
            elif ch == ':' and token.strip() and token.strip() not in keys:
                keys.append(token.strip())
                token = '\0'  # the value follows: not a key
            elif token != '\0' or ch == ',':
                token += ch
    return [k for k in keys if k != '\0']


def check_command(cmd, exe_targets):
    """Returns a list of problems (empty if the command is fine)."""
    problems = []
    cmd = cmd.replace('$(rospack find %s)' % PKG, ROOT)
    try:
        words = shlex.split(cmd)
    except ValueError as exc:
        return ['cannot be parsed as a shell command: %s' % exc]
    # Several commands on a line (a; b, a && b) are checked one by one.
    commands, cur = [], []
    for w in words:
        if w in (';', '&&', '||', '|'):
            commands.append(cur)
            cur = []
        else:
            cur.append(w)
    commands.append(cur)
    for argv in commands:
        if not argv:
            continue
        prog = argv[0]
        if prog in BUILTINS:
            continue
        if prog.startswith(DEVEL_LIB):
            target = prog[len(DEVEL_LIB):]
            if target not in exe_targets:
                problems.append('%s: no add_executable(%s) in CMakeLists.txt or cmake/*.cmake'
                                % (prog, target))
        elif '/' in prog:
            path = prog if os.path.isabs(prog) else os.path.join(ROOT, prog)
            if not os.path.isfile(path):
                problems.append('%s does not exist' % prog)
            elif not os.access(path, os.X_OK):
                problems.append('%s is not executable' % prog)
        elif shutil.which(prog) is None:
            problems.append('program %s is not on PATH' % prog)
        if prog == 'roslaunch':
            problems += check_roslaunch(argv[1:])
        if prog == 'rosservice' and len(argv) >= 3 and argv[1] == 'call':
            problems += check_rosservice(argv[2:])
        for a in argv[1:]:
            value = a.split(':=', 1)[1] if ':=' in a else a
            if value.startswith(ROOT + '/'):
                value = os.path.relpath(value, ROOT)
            first = value.split('/', 1)[0]
            if ('/' in value and not value.startswith('/') and first not in ('.ws',)
                    and os.path.isdir(os.path.join(ROOT, first))
                    and not os.path.exists(os.path.join(ROOT, value))):
                problems.append('%s does not exist in the checkout' % value)
    return problems


def check_roslaunch(args):
    problems = []
    positional = [a for a in args if ':=' not in a and not a.startswith('-')]
    if len(positional) < 2 or positional[0] != PKG:
        return ['roslaunch of a file outside %s (not checked): %s' % (PKG, ' '.join(args))] \
            if positional and positional[0] != PKG else []
    path = os.path.join(ROOT, 'launch', positional[1])
    if not os.path.isfile(path):
        return ['launch/%s does not exist' % positional[1]]
    declared = launch_args(path)
    for a in args:
        if ':=' in a and not a.startswith('_'):
            name = a.split(':=', 1)[0]
            if name not in declared:
                problems.append('launch/%s declares no argument %s' % (positional[1], name))
    return problems


def check_rosservice(args):
    service = args[0]
    if not service.startswith('/mass_spring_node/'):
        return []
    name = service.rsplit('/', 1)[1]
    camel = ''.join(p.capitalize() for p in name.split('_'))
    path = os.path.join(ROOT, 'srv', camel + '.srv')
    if not os.path.isfile(path):
        return ['%s: no srv/%s.srv (std_srvs services are not shown with fields)' % (service, camel)]
    if len(args) < 2:
        return []
    fields = srv_request_fields(path)
    return ['%s: srv/%s.srv has no request field %s' % (service, camel, k)
            for k in top_level_keys(args[1]) if k not in fields]


def check_rosrun_is_quiet():
    """The README's `rosrun mass_spring_sim ...` prints nothing but the program's own output: the
    workspace's package is a directory of links to the checkout's entries, so rosrun's `find -L`
    does not walk into a loop through .ws/ (it printed "File system loop detected" twice)."""
    if not shutil.which('rosrun'):
        return ['rosrun is not on PATH: run from scripts/test.sh, which sources '
                '.ws/devel/setup.bash']
    proc = subprocess.run(['rosrun', PKG, 'mass_spring_run', '--help'], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, universal_newlines=True, timeout=60)
    problems = []
    if 'usage: mass_spring_run' not in proc.stdout + proc.stderr:
        problems.append('rosrun %s mass_spring_run --help did not run the batch runner (is '
                        '.ws/devel/setup.bash sourced?): %s' % (PKG, proc.stderr.strip()[-300:]))
    problems += ['rosrun printed: ' + line for line in proc.stderr.splitlines()
                 if 'loop' in line.lower()]
    return problems


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.environ.get('MSS_E2E_RESULTS', '')
    if not out:
        print('usage: test_readme_commands.py OUTDIR (or MSS_E2E_RESULTS=OUTDIR)')
        return 2
    with open(os.path.join(ROOT, 'README.md')) as fh:
        commands = sh_commands(fh.read())
    targets = executables()
    cases = []
    for line, cmd in commands:
        t0 = time.time()
        problems = check_command(cmd, targets)
        label = 'README_line_%d: %s' % (line, re.sub(r'\s+', ' ', cmd)[:80])
        failure = None
        if problems:
            failure = 'README.md line %d: %s\n%s' % (line, cmd, '\n'.join(problems))
        cases.append((label, time.time() - t0, failure))
        print('%s %s' % ('FAIL' if failure else 'ok  ', label))
        for p in problems:
            print('     ' + p)
    if not commands:
        cases.append(('README_has_sh_blocks', 0.0, 'no ```sh block found in README.md'))
    t0 = time.time()
    problems = check_rosrun_is_quiet()
    cases.append(('rosrun_prints_no_find_loop', time.time() - t0,
                  '\n'.join(problems) if problems else None))
    print('%s rosrun_prints_no_find_loop' % ('FAIL' if problems else 'ok  '))
    for p in problems:
        print('     ' + p)
    return hr.report_cases(os.path.join(os.path.abspath(out), 'readme-commands.xml'),
                           'readme_commands', cases)


if __name__ == '__main__':
    sys.exit(main())
