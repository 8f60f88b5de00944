"""The three-dimensional box and spheres of drivengas.geometry."""

from __future__ import annotations

import math

import pytest

from drivengas import geometry
from drivengas.geometry import Box, Disk, Sphere


def test_box_dimensions_sides_and_measures():
    flat, cube = Box(30.0, 20.0), Box.cube(10.0)
    assert (flat.dimensions, flat.sides, flat.measure) == (2, (30.0, 20.0), 600.0)
    assert (cube.dimensions, cube.sides, cube.measure, cube.volume) == (3, (10.0,) * 3, 1e3, 1e3)
    assert cube.length("z") == 10.0
    with pytest.raises(ValueError, match="area, not a volume"):
        _ = flat.volume
    with pytest.raises(ValueError, match="no z side"):
        flat.length("z")
    with pytest.raises(ValueError, match="box lz = -1"):
        Box(1.0, 1.0, -1.0)


def test_phi_gas_is_the_volume_fraction_outside_the_spheres():
    box = Box.cube(20.0)
    spheres = [Sphere(5.0, 5.0, 5.0, 2.0), Sphere(15.0, 15.0, 15.0, 3.0)]
    free = 20.0**3 - 4.0 / 3.0 * math.pi * (2.0**3 + 3.0**3)
    assert geometry.phi_gas(1000, box, spheres) == pytest.approx(1000 * 4.0 / 3.0 * math.pi / free)
    # the 2D definition is unchanged
    assert geometry.phi_gas(10, Box.square(10.0)) == pytest.approx(10 * math.pi / 100.0)


def test_spheres_overlap_through_the_periodic_boundary():
    box = Box.cube(20.0)
    a = Sphere(1.0, 10.0, 10.0, 2.0)
    assert geometry.overlap(a, Sphere(18.5, 10.0, 10.0, 2.0), box)  # 2.5 apart across x = 0
    assert not geometry.overlap(a, Sphere(16.5, 10.0, 10.0, 2.0), box)  # 4.5 apart
    assert not geometry.overlap(a, Sphere(18.5, 10.0, 10.0, 2.0))  # no box: 17.5 apart
    assert geometry.contact_distance(a, Sphere(0, 0, 0, 3.0), (0.0, 0.0, 1.0)) == 5.0


def test_validate_refuses_mixed_dimensions_and_oversized_spheres():
    with pytest.raises(ValueError, match="is a sphere: a 2D box holds intruders of shape disk"):
        geometry.validate_intruders([Sphere(5, 5, 5, 1)], Box.square(20.0))
    with pytest.raises(ValueError, match="is a disk: a 3D box holds intruders of shape sphere"):
        geometry.validate_intruders([Disk(5, 5, 1)], Box.cube(20.0))
    with pytest.raises(ValueError, match="does not fit in the box side"):
        geometry.validate_intruders([Sphere(5, 5, 5, 6.0)], Box(20.0, 20.0, 10.0))
    with pytest.raises(ValueError, match=r"at \(1, 10, 10\) and B at \(18.5, 10, 10\) overlap"):
        geometry.validate_intruders(
            [Sphere(1.0, 10.0, 10.0, 2.0), Sphere(18.5, 10.0, 10.0, 2.0)], Box.cube(20.0)
        )
    geometry.validate_intruders([Sphere(5, 5, 5, 2.0), Sphere(15, 5, 5, 2.0)], Box.cube(20.0))
    assert geometry.shapes_for(3) == ("sphere",)
    with pytest.raises(ValueError, match="must be 2 or 3"):
        geometry.shapes_for(4)
