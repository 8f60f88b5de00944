"""netCDF results: round trip, provenance, atomic writes."""

import json

import numpy as np
import pytest
import xarray as xr

from drivengas import io


def small_dataset() -> xr.Dataset:
    return xr.Dataset(
        {"force": ("d", np.array([1.0, 2.0]), {"units": "T_MF/R", "long_name": "force"})},
        coords={"d": ("d", [20.0, 30.0], {"units": "R"})},
        attrs={"phi": 0.2},
    )


def test_round_trip_keeps_units_and_adds_provenance(tmp_path):
    path = io.write_dataset(small_dataset(), tmp_path / "a" / "r.nc", config={"phi": 0.2})
    back = io.read_dataset(path)
    xr.testing.assert_identical(back["force"], small_dataset()["force"])
    assert back.attrs["phi"] == 0.2
    assert back.attrs["config_json"] == '{"phi": 0.2}'
    assert back.attrs["drivengas_version"]


def test_the_attributes_alone_are_those_xarray_reads(tmp_path):
    ds = small_dataset().assign_attrs(
        n=3000, seed=2**63 - 1, text="a = 1\n", nan=float("nan"), series=[1.0, 2.0]
    )
    path = io.write_dataset(ds, tmp_path / "r.nc")
    attrs = io.read_attributes(path)
    expected = io.read_dataset(path).attrs
    assert attrs.keys() == expected.keys()
    for name, value in expected.items():
        np.testing.assert_array_equal(attrs[name], value, err_msg=name)
    assert type(attrs["n"]) is int and attrs["seed"] == 2**63 - 1 and attrs["text"] == "a = 1\n"
    assert type(attrs["phi"]) is float


def test_failed_write_leaves_nothing(tmp_path):
    ds = small_dataset()
    ds.attrs["bad"] = {"a": object()}  # not storable in netCDF
    target = tmp_path / "r.nc"
    with pytest.raises((TypeError, ValueError)):
        io.write_dataset(ds, target)
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_the_old_file(tmp_path):
    target = io.write_dataset(small_dataset(), tmp_path / "r.nc")
    before = target.read_bytes()
    ds = small_dataset()
    ds.attrs["bad"] = {"a": object()}
    with pytest.raises((TypeError, ValueError)):
        io.write_dataset(ds, target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.nc"]


def test_dump_json_is_strict():
    value = {"a": np.float64(1.5), "b": [np.nan, np.inf, np.int64(3)], "c": (1, -np.inf)}
    text = io.dump_json(value)
    assert json.loads(text) == {"a": 1.5, "b": [None, None, 3], "c": [1, None]}
    assert "NaN" not in text and "Infinity" not in text
    assert io.dump_json({"x": 1}, indent=2) == '{\n  "x": 1\n}'
