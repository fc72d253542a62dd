#!/usr/bin/python3
"""scripts/service_client.py's checks as a rostest case (test/clients.test): they pass against
the node the launch file starts, or the case fails with their output."""
import os
import sys
import unittest

import rostest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'scripts'))
import service_client  # noqa: E402


class Clients(unittest.TestCase):
    def test_messages_and_services(self):
        argv = sys.argv
        sys.argv = argv[:1]  # rostest's own arguments are not a node name
        try:
            rc = service_client.main()
        finally:
            sys.argv = argv
        self.assertEqual(rc, 0, 'service_client.py: %d of %d checks failed'
                         % (service_client.CHECKS.count(False), len(service_client.CHECKS)))


if __name__ == '__main__':
    rostest.rosrun('mass_spring_sim_consumer', 'clients', Clients)
