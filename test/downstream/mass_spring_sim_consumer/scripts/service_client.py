#!/usr/bin/python3
"""What a package that builds on mass_spring_sim does with its messages and services from Python,
against a running mass_spring_node on the shipped cloth (one body "cloth", 20 x 20 nodes, corners
0 and 19 pinned) started paused (~start_paused), like src/service_client.cpp:

- ~state (mass_spring_sim.msg.State): the body, its 400 nodes, the pins, paused;
- ~nearest_node (mass_spring_sim.srv.NearestNode) at corner 0's published position: node 0 of
  "cloth" at distance 0;
- ~step (mass_spring_sim.srv.Step) of 3 outer steps: 3 taken, the simulated time 3 outer steps on;
- ~pin (mass_spring_sim.srv.Pin) of node 399: then ~state shows it pinned; of an unknown body:
  refused, naming it.

    service_client.py [NODE]     NODE: the node's name, /mass_spring_node by default

Prints one line per check and exits 1 naming what failed.
"""
import sys

import rospy
from geometry_msgs.msg import Point
from mass_spring_sim.msg import State
from mass_spring_sim.srv import NearestNode, Pin, Step

CHECKS = []


def check(ok, what):
    CHECKS.append(bool(ok))
    print('%s %s' % ('ok  ' if ok else 'FAIL', what))
    sys.stdout.flush()


def call(node, name, kind, **request):
    """The response of service node/name, or None (and a failed check) if the call fails."""
    try:
        return rospy.ServiceProxy(node + '/' + name, kind)(**request)
    except (rospy.ServiceException, rospy.ROSException) as e:
        check(False, '~%s: the call failed: %s' % (name, e))
        return None


def state_where(node, condition, timeout=10.0):
    """The first ~state within `timeout` s for which condition(state) holds, or the last one."""
    deadline = rospy.get_time() + timeout
    last = None
    while not rospy.is_shutdown() and rospy.get_time() < deadline:
        try:
            last = rospy.wait_for_message(node + '/state', State, timeout=max(0.1, deadline -
                                                                              rospy.get_time()))
        except rospy.ROSException:
            break
        if condition(last):
            break
    return last


def main():
    node = sys.argv[1] if len(sys.argv) > 1 else '/mass_spring_node'
    rospy.init_node('mass_spring_sim_consumer_py', anonymous=True)
    try:
        rospy.wait_for_service(node + '/step', timeout=30.0)
    except rospy.ROSException:
        print('FAIL no service %s/step within 30 s' % node)
        return 1
    s = state_where(node, lambda s: True)
    check(s is not None, 'a ~state message within 10 s')
    if s is None:
        return 1
    check(list(s.body_names) == ['cloth'] and list(s.body_node_count) == [400] and
          len(s.positions) == 400 and s.live_nodes == 400,
          '~state: one body "cloth" of 400 nodes (got %s, %d positions)'
          % (list(s.body_names), len(s.positions)))
    check(len(s.pinned) == 400 and s.pinned[0] and s.pinned[19] and not s.pinned[399],
          '~state: nodes 0 and 19 pinned, 399 not')
    check(s.paused, '~state: paused')

    r = call(node, 'nearest_node', NearestNode, point=s.positions[0])
    if r is not None:
        check(r.success and r.body == 'cloth' and r.node == 0 and r.distance <= 1e-12,
              "~nearest_node at node 0's position: %s node %d at %.9g m %s"
              % (r.body, r.node, r.distance, r.message))

    r = call(node, 'step', Step, steps=3)
    if r is not None:
        expected = s.sim_time + 3 * s.outer_step
        check(r.success and r.steps_taken == 3 and abs(r.sim_time - expected) <= 1e-9,
              '~step 3: %d taken, sim_time %.9g s, expected %.9g s %s'
              % (r.steps_taken, r.sim_time, expected, r.message))

    r = call(node, 'pin', Pin, body='cloth', nodes=[399], pinned=True, positions=[])
    if r is not None:
        check(r.success, '~pin cloth node 399: %s' % (r.message or 'success'))
        after = state_where(node, lambda s: len(s.pinned) == 400 and s.pinned[399])
        check(after is not None and after.pinned[399], '~state after ~pin: node 399 pinned')

    r = call(node, 'pin', Pin, body='no_such_body', nodes=[0], pinned=True,
             positions=[Point(0.0, 0.0, 1.0)])
    if r is not None:
        check(not r.success and 'no_such_body' in r.message,
              '~pin of an unknown body refused: %s' % r.message)

    failed = CHECKS.count(False)
    if failed:
        print('service_client.py: %d of %d checks failed' % (failed, len(CHECKS)))
        return 1
    print('service_client.py: all %d checks passed' % len(CHECKS))
    return 0


if __name__ == '__main__':
    sys.exit(main())
