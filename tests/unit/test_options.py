"""ffmip.FilterOptions: generated from the native struct, checked, serialised,
and the one source of the command line's flags and stats.json's options."""

from __future__ import annotations

import argparse
import dataclasses
import json

import numpy as np
import pytest

import ffmip
from ffmip import _native
from ffmip import bake as writer
from ffmip import options as O
from ffmip import synthetic

NATIVE = {f["name"]: f for f in _native.filter_option_fields()}
NON_DEFAULT = {  # a valid value other than the default for every field
    "mode": "ewa",
    "M": 32,
    "snapping": "integer",
    "weights": "float",
    "isotropy_limit": 3.5,
    "two_windows": False,
    "collapsed": "box",
    "midline_width": 1.25,
    "exact_window": "fit",
    "ewa_max_anisotropy": 8.0,
    "fa_max_probes": 7,
    "supersample": 3,
    "threads": 2,
}


def _non_default(f) -> object:
    if f.name in NON_DEFAULT:
        return NON_DEFAULT[f.name]
    # a field added since: its other choice, or a value inside its range
    meta = f.metadata
    if meta["kind"] == "bool":
        return not f.default
    if meta["choices"]:
        return next(c for c in meta["choices"] if c != f.default)
    return f.default + 1


def test_native_struct_dataclass_cli_flags_and_stats_keys_stay_in_step():
    """One list of options: the native struct's attributes, its metadata, the
    dataclass's fields, the bake's generated flags and stats.json's options."""
    struct = _native.FilterOptions()
    attributes = {n for n in dir(struct) if not n.startswith("_")}
    fields = dataclasses.fields(ffmip.FilterOptions)
    names = [f.name for f in fields]
    assert names == list(NATIVE) and set(names) == attributes
    for f in fields:
        native = NATIVE[f.name]
        assert f.default == native["default"], f.name
        assert {k: f.metadata[k] for k in ("kind", "doc", "choices", "minimum", "maximum")} == {
            k: native[k] for k in ("kind", "doc", "choices", "minimum", "maximum")
        }, f.name
        value = getattr(struct, f.name)
        assert (value.name if native["kind"] == "enum" else value) == f.default, f.name
        if native["kind"] == "enum":
            assert tuple(native["choices"]) == tuple(type(value).__members__), f.name
    parser = argparse.ArgumentParser()
    O.add_arguments(parser)
    dests = {a.dest: a for a in parser._actions if a.dest != "help"}
    assert list(dests) == names
    assert all(a.option_strings[0] == "--" + n.replace("_", "-") for n, a in dests.items())
    header = writer.stats_header(ffmip.FilterOptions(), wrap="repeat", uv_map=None)
    assert list(header["options"]) == names


def test_choice_lists_come_from_the_native_enums():
    assert ffmip.MODES == tuple(_native.Mode.__members__)
    assert ffmip.SNAPPINGS == tuple(_native.Snapping.__members__)
    assert ffmip.WRAPS == tuple(_native.Wrap.__members__)
    assert ffmip.TABLE_M == (8, 16, 32, 64) == tuple(NATIVE["M"]["choices"])
    assert "ffm" in ffmip.MODES and "reference" in ffmip.MODES


def test_every_field_round_trips_through_to_dict_json_and_from_dict():
    opts = ffmip.FilterOptions(**{f.name: _non_default(f) for f in dataclasses.fields(ffmip.FilterOptions)})
    assert opts != ffmip.FilterOptions()
    d = opts.to_dict()
    assert list(d) == list(NATIVE)
    again = ffmip.FilterOptions.from_dict(json.loads(json.dumps(d)))
    assert again == opts and again.to_dict() == d
    assert ffmip.FilterOptions.from_dict({}) == ffmip.FilterOptions()


def test_from_dict_refuses_unknown_keys_by_name():
    with pytest.raises(ffmip.OptionValueError, match="unknown filter options 'bogus', 'M2'"):
        ffmip.FilterOptions.from_dict({"M": 8, "bogus": 1, "M2": 3})
    with pytest.raises(ffmip.OptionTypeError, match="mapping"):
        ffmip.FilterOptions.from_dict([("M", 8)])
    with pytest.raises(ffmip.OptionValueError, match=r"\bM\b"):
        ffmip.FilterOptions.from_dict({"M": 12})


def test_frozen_replace_and_numpy_scalars():
    opts = ffmip.FilterOptions(M=np.int64(32), isotropy_limit=np.float32(3), two_windows=np.bool_(False))
    assert (opts.M, opts.isotropy_limit, opts.two_windows) == (32, 3.0, False)
    assert type(opts.M) is int and type(opts.isotropy_limit) is float and type(opts.two_windows) is bool
    json.dumps(opts.to_dict())
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.M = 8
    other = opts.replace(mode="trilinear", M=8)
    assert (other.mode, other.M, other.isotropy_limit, opts.M) == ("trilinear", 8, 3.0, 32)
    with pytest.raises(ffmip.OptionTypeError, match="unknown filter option 'bogus'"):
        opts.replace(bogus=1)
    with pytest.raises(ffmip.OptionValueError, match="M must be one of"):
        opts.replace(M=12)


@pytest.mark.parametrize("kw,exc", [
    (dict(mode="bicubic"), ffmip.OptionValueError),
    (dict(mode=3), ffmip.OptionTypeError),
    (dict(M=12), ffmip.OptionValueError),
    (dict(M=16.0), ffmip.OptionTypeError),
    (dict(threads=-1), ffmip.OptionValueError),
    (dict(isotropy_limit=float("nan")), ffmip.OptionValueError),
    (dict(supersample=257), ffmip.OptionValueError),
    (dict(two_windows=1), ffmip.OptionTypeError),
])
def test_constructor_checks_every_field(kw, exc):
    (name,) = kw
    with pytest.raises(exc, match=rf"\b{name}\b") as info:
        ffmip.FilterOptions(**kw)
    assert isinstance(info.value, ffmip.Error)
    assert isinstance(info.value, TypeError if exc is ffmip.OptionTypeError else ValueError)


def test_class_docstring_lists_every_field_with_its_doc_and_default():
    doc = ffmip.FilterOptions.__doc__
    for name, f in NATIVE.items():
        line = next(l for l in doc.splitlines() if l.strip().startswith(f"{name} ("))
        assert f"Default: {f['default']!r}." in line, name
        assert f["doc"].split(".")[0] in doc, name


@pytest.fixture(scope="module")
def mip():
    rng = np.random.default_rng(5)
    return ffmip.MipMap(rng.uniform(0, 1, (64, 64, 3)).astype(np.float32))


def test_filter_takes_options_a_mode_name_or_fields(mip):
    quads = synthetic.standard_sets(64, n=200)["aniso_4"]
    opts = ffmip.FilterOptions(mode="ffm_adaptive", M=32, isotropy_limit=4.0)
    base = ffmip.filter(mip, quads, opts).colors
    assert np.array_equal(ffmip.filter(mip, quads, mode="ffm_adaptive", M=32, isotropy_limit=4.0).colors, base)
    assert np.array_equal(ffmip.filter(mip, quads, "ffm_adaptive", M=32, isotropy_limit=4.0).colors, base)
    # keyword fields override the options value
    assert np.array_equal(ffmip.filter(mip, quads, opts, M=8).colors,
                          ffmip.filter(mip, quads, opts.replace(M=8)).colors)
    assert not np.array_equal(ffmip.filter(mip, quads, opts, M=8).colors, base)
    with pytest.raises(ffmip.OptionTypeError, match="options must be"):
        ffmip.filter(mip, quads, 16)
    with pytest.raises(ffmip.OptionTypeError, match="unknown filter option 'bogus'"):
        ffmip.filter(mip, quads, bogus=1)
    with pytest.raises(ffmip.OptionTypeError, match="mode given twice"):
        ffmip.filter(mip, quads, "ffm", mode="ewa")



def test_checked_options_are_kept_by_type_and_repr_not_by_equality(mip):
    # as_options keeps what it checked for a mode name and fields: a value
    # equal to a kept one but of another type, or another sign of zero, is
    # checked again, and a refusal is never kept.
    quads = synthetic.standard_sets(64, n=20)["isotropic"]
    first = O.as_options("ffm", threads=1, midline_width=0.0)
    assert O.as_options("ffm", threads=1, midline_width=0.0) is first
    assert O.as_options("ffm", midline_width=0.0, threads=1) == first
    assert O.as_options("ffm", threads=np.int64(1), midline_width=0.0) == first
    assert repr(O.as_options("ffm", threads=1, midline_width=-0.0).midline_width) == "-0.0"
    for _ in range(2):
        ffmip.filter(mip, quads, "ffm", threads=1)  # kept; True == 1 is not
        with pytest.raises(ffmip.OptionTypeError, match="threads must be an int"):
            ffmip.filter(mip, quads, "ffm", threads=True)
        ffmip.filter(mip, quads, "ffm", M=16)
        with pytest.raises(ffmip.OptionTypeError, match="M must be an int"):
            ffmip.filter(mip, quads, "ffm", M=16.0)
        with pytest.raises(ffmip.OptionValueError, match="isotropy_limit must be finite"):
            ffmip.filter(mip, quads, "ffm_adaptive", isotropy_limit=float("nan"))
        with pytest.raises(ffmip.OptionTypeError, match="unknown filter option 'bogus'"):
            ffmip.filter(mip, quads, "ffm", bogus=[1])
    assert np.array_equal(ffmip.filter(mip, quads, "ffm", M=16, threads=1).colors,
                          ffmip.filter(mip, quads, ffmip.FilterOptions(mode="ffm", M=16, threads=1)).colors)

def _parse(argv, **kw):
    parser = argparse.ArgumentParser()
    O.add_arguments(parser, **kw)
    return parser, parser.parse_args(argv)


def test_cli_flags_give_options_and_override_a_base():
    _, args = _parse([])
    assert O.options_from_args(args) == ffmip.FilterOptions()
    _, args = _parse(["--isotropy-limit", "3", "--M", "64", "--no-two-windows", "--collapsed", "box",
                      "--midline-width", "0.5"])
    opts = O.options_from_args(args)
    assert opts == ffmip.FilterOptions(isotropy_limit=3.0, M=64, two_windows=False, collapsed="box", midline_width=0.5)
    base = ffmip.FilterOptions(mode="ewa", M=8, supersample=2)
    _, args = _parse(["--supersample", "5"], exclude=("mode",))
    assert O.options_from_args(args, base) == base.replace(supersample=5)
    with pytest.raises(ffmip.OptionValueError, match="isotropy_limit"):
        O.options_from_args(_parse(["--isotropy-limit", "0.5"])[1])


def test_cli_flags_refuse_what_argparse_can_check(capsys):
    parser, _ = _parse([])
    for argv in (["--M", "12"], ["--snapping", "round"], ["--threads", "x"]):
        with pytest.raises(SystemExit) as e:
            parser.parse_args(argv)
        assert e.value.code == 2
    assert "invalid choice" in capsys.readouterr().err
    help_text = parser.format_help()
    for name in NATIVE:
        assert O.flag(name) in help_text
