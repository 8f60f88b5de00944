import pytest
from hypothesis import settings

# numba compiles on the first call: no per-example deadline
settings.register_profile("md", deadline=None, max_examples=200)
settings.load_profile("md")


@pytest.fixture(scope="session")
def reference_state():
    """Paper reference geometry, reduced: box and two disk intruders."""
    from drivengas.geometry import Box, Disk

    return Box.square(60.0), (Disk(15.0, 30.0, 5.0), Disk(45.0, 30.0, 5.0))


def pytest_collection_modifyitems(config, items):
    """Validation tests are opt in (``-m validation``), as the marker says."""
    if "validation" in (config.option.markexpr or ""):
        return
    skip = pytest.mark.skip(reason="long validation: run with -m validation")
    for item in items:
        if "validation" in item.keywords:
            item.add_marker(skip)
