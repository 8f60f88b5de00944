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
