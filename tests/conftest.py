"""Test-session setup shared by every test: an isolated, loopback-only DDS domain."""

from __future__ import annotations

import os

# Each pytest run gets a domain of its own so two runs on one machine never cross, and DDS
# never leaves loopback whatever the caller's environment says. Set before rclpy is imported.
_DOMAIN = os.environ.get('FUZZYPI_TEST_DOMAIN_ID') or str(100 + os.getpid() % 100)
os.environ['ROS_DOMAIN_ID'] = _DOMAIN
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)


def pytest_report_header(config):
    return f'ROS_DOMAIN_ID={_DOMAIN} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST'
