"""_native.filter_option_fields() against the bound FilterOptions and enums:
the metadata, the attributes and the defaults all come from options.h's one
field list, and must stay in step."""

import math

import pytest

from ffmip import _native

ENUMS = {
    "mode": _native.Mode,
    "snapping": _native.Snapping,
    "collapsed": _native.Collapsed,
    "exact_window": _native.ExactWindow,
    "weights": _native.Weights,
    "preset": _native.Preset,
}
KINDS = {"enum", "int", "float", "bool"}


def bound_attributes() -> list[str]:
    """The data attributes pybind11 bound on FilterOptions (def_readwrite
    makes properties), in definition order."""
    return [name for name, value in vars(_native.FilterOptions).items() if isinstance(value, property)]


def fields() -> list[dict]:
    return _native.filter_option_fields()


def test_fields_are_the_bound_attributes_in_struct_order():
    assert [f["name"] for f in fields()] == bound_attributes()
    assert len(fields()) == 15


def test_every_field_has_its_keys_and_a_doc():
    for f in fields():
        assert set(f) == {"name", "kind", "default", "doc", "choices", "minimum", "maximum"}, f
        assert f["kind"] in KINDS, f
        assert isinstance(f["doc"], str) and len(f["doc"]) > 20, f
        # The attribute carries the same doc.
        assert getattr(_native.FilterOptions, f["name"]).__doc__ == f["doc"]


def test_defaults_are_the_default_constructed_struct():
    opt = _native.FilterOptions()
    for f in fields():
        value = getattr(opt, f["name"])
        if f["kind"] == "enum":
            assert f["default"] == value.name, f
        else:
            assert f["default"] == value and type(f["default"]) is type(value), f


def test_enum_choices_are_the_bound_members():
    by_name = {f["name"]: f for f in fields()}
    assert {name for name, f in by_name.items() if f["kind"] == "enum"} == set(ENUMS)
    for name, enum in ENUMS.items():
        assert by_name[name]["choices"] == tuple(enum.__members__), name
        assert by_name[name]["minimum"] is None and by_name[name]["maximum"] is None
    assert by_name["mode"]["choices"][:5] == ("nearest", "bilinear", "trilinear", "footprint_assembly", "ffm")
    assert by_name["mode"]["default"] == "ffm"
    assert by_name["snapping"]["default"] == "midpoint"


def test_ranges_and_choices():
    by_name = {f["name"]: f for f in fields()}
    ranges = {name: (f["minimum"], f["maximum"]) for name, f in by_name.items() if f["kind"] in ("int", "float")}
    assert ranges == {
        "M": (None, None),
        "isotropy_limit": (1.0, None),
        "two_window_limit": (1.0, None),
        "midline_width": (0.0, None),
        "ewa_max_anisotropy": (1.0, 1024.0),
        "fa_max_probes": (1, 1024),
        "supersample": (1, 256),
        "threads": (0, None),
    }
    assert by_name["M"]["choices"] == (8, 16, 32, 64)
    assert [name for name, f in by_name.items() if f["kind"] == "bool"] == ["two_windows"]
    for f in by_name.values():
        if f["kind"] != "enum" and f["name"] != "M":
            assert f["choices"] is None, f
        for key in ("minimum", "maximum"):
            if f[key] is not None:
                assert type(f[key]) is (int if f["kind"] == "int" else float), f


def test_wrap_names():
    assert tuple(_native.Wrap.__members__) == ("repeat", "clamp", "black", "mirror")


def test_filter_path_replaces_path():
    import ffmip

    assert ffmip.FilterPath is _native.FilterPath
    assert not hasattr(_native, "Path") and not hasattr(ffmip, "Path")
    assert int(ffmip.FilterPath.INVALID) == 255


@pytest.mark.parametrize(
    "name, value",
    [("M", 12), ("isotropy_limit", 0.5), ("isotropy_limit", math.nan), ("two_window_limit", 0.5),
     ("two_window_limit", math.inf), ("midline_width", -1.0),
     ("midline_width", math.inf), ("ewa_max_anisotropy", 0.0), ("ewa_max_anisotropy", 1025.0), ("fa_max_probes", 0),
     ("fa_max_probes", 1025), ("supersample", 257), ("threads", -1)],
)
def test_native_filter_rechecks_every_range(name, value):
    import numpy as np

    mip = _native.MipMap(np.zeros((4, 4, 1), np.float32), _native.Wrap.repeat, _native.Wrap.repeat)
    quads = np.array([[[0.1, 0.1], [0.2, 0.1], [0.2, 0.2], [0.1, 0.2]]])
    opt = _native.FilterOptions()
    _native.filter(mip, quads, opt)
    setattr(opt, name, value)
    with pytest.raises(ValueError, match=f"FilterOptions.{name} is out of its range"):
        _native.filter(mip, quads, opt)
