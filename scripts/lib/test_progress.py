#!/usr/bin/python3
"""Progress of `catkin_make tests && catkin_make run_tests`, read from its output on stdin (the
full output goes to .ws/test.log): the build's percentage every tenth, then one line per test
program or rostest as it starts and one with its result, with the minutes since the start.

    ... 2>&1 | tee .ws/test.log | scripts/lib/test_progress.py
"""
import re
import sys
import time

START = time.monotonic()
PERCENT = re.compile(r"^\[ *(\d+)%\]")
RESULTS_FILE = re.compile(r"--results-filename (\S+)\.xml|--gtest_output=xml:\S*/([^/\s]+)\.xml")
GTEST_DONE = re.compile(r"^\[  (PASSED|FAILED)  \] (\d+) tests?")
ROSTEST_DONE = re.compile(r"^ \* RESULT: (\w+)")


def say(text):
    sys.stdout.write("[test] %5.1f min  %s\n" % ((time.monotonic() - START) / 60.0, text))
    sys.stdout.flush()


def main():
    tenth = -1
    running = None
    for line in sys.stdin:
        m = PERCENT.match(line)
        if m and running is None and int(m.group(1)) // 10 > tenth:
            tenth = int(m.group(1)) // 10
            say("building the tests: %d %%" % (10 * tenth))
            continue
        m = RESULTS_FILE.search(line)
        if m:
            running = m.group(1) or m.group(2)
            say("running %s" % running)
            continue
        m = GTEST_DONE.match(line)
        if m and running:
            say("  %s: %s tests %s" % (running, m.group(2), m.group(1).lower()))
            continue
        m = ROSTEST_DONE.match(line.replace("\x1b[32m", "").replace("\x1b[1;31m", ""))
        if m and running:
            say("  %s: %s" % (running, m.group(1).lower()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
