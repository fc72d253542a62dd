#!/usr/bin/python3
"""Tests of scripts/count_results.py, the script that judges every CI run (catkin_make run_tests
exits 0 whatever fails). Each case writes JUnit files as gtest, rosunit and rostest write them
into a fresh folder, runs the script as test.sh does and checks its exact lines and exit code.

  test_count_results.py OUTDIR     writes OUTDIR/tools-count_results.xml (JUnit)
"""
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, 'scripts'))
import headless_rviz as hr  # noqa: E402  (report_cases only)

COUNT = os.path.join(ROOT, 'scripts', 'count_results.py')

GTEST_PASS = ('<testsuites><testsuite name="S"><testcase name="a" classname="S"/>'
              '<testcase name="b" classname="S"/></testsuite></testsuites>')
GTEST_FAIL = ('<testsuites><testsuite name="S"><testcase name="a" classname="S">'
              '<failure message="t.cpp:10&#10;Expected equality of these values:&#10;  x&#10;'
              '    Which is: 1&#10;  2" type=""/></testcase><testcase name="b" classname="S"/>'
              '</testsuite></testsuites>')
GTEST_SKIP = ('<testsuites><testsuite name="S"><testcase name="a" classname="S">'
              '<skipped message="no threads"/></testcase></testsuite></testsuites>')
ROSUNIT_FAIL = ('<testsuite name="r"><testcase classname="__main__.T" name="test_x">'
                '<failure type="AssertionError">False is not true : no bag written\n'
                '  File "/usr/lib/python3.11/unittest/case.py", line 57, in testPartExecutor\n'
                '    yield\n  File "/some/where/test_rosbag.py", line 48, in record\n'
                '    self.assertTrue(ok)\n</failure></testcase></testsuite>')
WRAPPER_PASS = '<testsuite><testcase classname="w" name="launch"/></testsuite>'
WRAPPER_FAIL = ('<testsuite><testcase classname="w" name="launch">'
                '<error message="test [x] did not generate test results"/></testcase></testsuite>')


def run(files, *args):
    """Writes {relative path: text} into a new folder, runs count_results.py on it."""
    with tempfile.TemporaryDirectory() as d:
        for rel, text in files.items():
            path = os.path.join(d, rel)
            os.makedirs(os.path.dirname(path), exist_ok=True)
            with open(path, 'w') as f:
                f.write(text)
        p = subprocess.run([sys.executable, COUNT, d] + list(args), capture_output=True,
                           text=True, timeout=60)
        return p.stdout.splitlines(), p.returncode


def expect(files, args, lines, rc):
    got, got_rc = run(files, *args)
    problems = []
    if got != lines:
        problems.append('lines: expected %r, got %r' % (lines, got))
    if got_rc != rc:
        problems.append('exit code: expected %d, got %d' % (rc, got_rc))
    return '\n'.join(problems) or None


CASES = [
    ('all_passed', lambda: expect({'p/gtest-a.xml': GTEST_PASS}, [], ['2 passed, 0 failed'], 0)),
    ('gtest_failure_names_case_and_message', lambda: expect(
        {'p/gtest-a.xml': GTEST_FAIL}, [],
        ['FAILED: S.a (gtest-a.xml): t.cpp:10 | Expected equality of these values: | x | '
         'Which is: 1', '1 passed, 1 failed'], 1)),
    ('rosunit_failure_gives_message_and_innermost_line', lambda: expect(
        {'p/rosunit-r.xml': ROSUNIT_FAIL}, [],
        ['FAILED: __main__.T.test_x (rosunit-r.xml): False is not true : no bag written '
         '(at test_rosbag.py:48)', '0 passed, 1 failed'], 1)),
    ('skipped_is_counted_apart', lambda: expect(
        {'p/gtest-a.xml': GTEST_PASS, 'p/gtest-b.xml': GTEST_SKIP}, [],
        ['2 passed, 0 failed, 1 skipped'], 0)),
    ('passing_rostest_wrapper_is_not_counted', lambda: expect(
        {'p/gtest-a.xml': GTEST_PASS, 'p/rostest-w.xml': WRAPPER_PASS}, [],
        ['2 passed, 0 failed'], 0)),
    ('failing_rostest_wrapper_is_counted', lambda: expect(
        {'p/rostest-w.xml': WRAPPER_FAIL}, [],
        ['FAILED: w.launch (rostest-w.xml): test [x] did not generate test results',
         '0 passed, 1 failed'], 1)),
    ('missing_expected_file_fails', lambda: expect(
        {'p/gtest-a.xml': GTEST_PASS}, ['--expect', 'p/gtest-a.xml', 'p/gtest-gone.xml'],
        ['FAILED: p/gtest-gone.xml: no result file (the step that writes it did not finish)',
         '2 passed, 1 failed'], 1)),
    ('file_without_cases_fails', lambda: expect(
        {'p/gtest-a.xml': GTEST_PASS, 'p/gtest-empty.xml': '<testsuites/>'}, [],
        ['FAILED: gtest-empty.xml: no test case in it (nothing ran)', '2 passed, 1 failed'], 1)),
    ('unreadable_file_fails', lambda: expect(
        {'p/gtest-a.xml': GTEST_PASS, 'p/gtest-cut.xml': '<testsuites><testsuite'}, [],
        ['FAILED: gtest-cut.xml: unreadable result file (unclosed token: line 1, column 12)',
         '2 passed, 1 failed'], 1)),
    ('failed_build_is_counted', lambda: expect(
        {'p/gtest-a.xml': GTEST_PASS}, ['--build-failed', '2'],
        ['FAILED: building or running the tests (catkin_make run_tests)', '2 passed, 1 failed'],
        1)),
    ('nothing_ran_is_a_failure', lambda: expect({}, [], ['0 passed, 0 failed'], 1)),
]


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else '.'
    cases = []
    for name, case in CASES:
        t0 = time.time()
        failure = case()
        cases.append((name, time.time() - t0, failure))
        print('%s %s' % ('FAIL' if failure else 'ok  ', name))
        if failure:
            print('     ' + failure.replace('\n', '\n     '))
    return hr.report_cases(os.path.join(os.path.abspath(out), 'tools-count_results.xml'),
                           'count_results', cases)


if __name__ == '__main__':
    sys.exit(main())
