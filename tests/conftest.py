"""Test-session setup shared by every test: an isolated, loopback-only DDS domain."""

from __future__ import annotations

import os

from fuzzypi_experiments.supervisor import domain_id  # ROS-free: no rclpy imported yet

# Each pytest run gets a domain of its own (the tests' range, apart from make demo's and make
# bench's) and DDS never leaves loopback whatever the caller's environment says. Set before
# rclpy is imported.
_DOMAIN = os.environ.get('FUZZYPI_TEST_DOMAIN_ID') or str(domain_id('tests'))
os.environ['ROS_DOMAIN_ID'] = _DOMAIN
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)


def pytest_report_header(config):
    return f'ROS_DOMAIN_ID={_DOMAIN} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST'
