"""Fixtures for system tests: every test graph gets its own ROS_DOMAIN_ID and its processes always stop."""

import pytest
from exo_tools.core.procs import ProcessGroup, ros_env, unique_domain_id


@pytest.fixture
def domain_id() -> int:
    return unique_domain_id()


@pytest.fixture
def graph_env(domain_id):
    return ros_env(domain_id)


@pytest.fixture
def graph():
    """A ProcessGroup stopped (SIGINT -> SIGTERM -> SIGKILL) at teardown, even when the test fails."""
    group = ProcessGroup()
    try:
        yield group
    finally:
        group.stop_all()
