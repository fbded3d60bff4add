"""The hostile-input and fault suite: ``pytest test/hostile`` (``-m "not graph"`` leaves out the multi-process
tests)."""


def pytest_configure(config):
    config.addinivalue_line("markers", "graph: starts node processes over Cyclone DDS (seconds each)")
