"""The filter options as one value: :class:`FilterOptions`.

Its fields, their order, defaults, docs, choices and ranges are generated from
the native struct (``addon/native/options.h``, exported as
``_native.filter_option_fields()``), so the C++ header is the one place an
option is defined. Everything that carries options is built from this class:
:func:`ffmip.filter`'s keyword arguments, the command line's flags
(:func:`add_arguments`), ``stats.json`` (:meth:`FilterOptions.to_dict`) and
the add-on's properties (``dataclasses.fields(FilterOptions)``, whose
``metadata`` holds "kind", "doc", "choices", "minimum" and "maximum").
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import numbers

import numpy as np

from . import _native
from .errors import OptionTypeError, OptionValueError

#: The native metadata, one dict per field in struct order.
FIELDS = tuple(dict(f) for f in _native.filter_option_fields())
_BY_NAME = {f["name"]: f for f in FIELDS}
# The pybind11 enum of each enum field, found from the default struct's value.
_ENUMS = {f["name"]: type(getattr(_native.FilterOptions(), f["name"])) for f in FIELDS if f["kind"] == "enum"}

#: Filter modes, in the native enum's order.
MODES = tuple(_BY_NAME["mode"]["choices"])
#: FFM corner snappings.
SNAPPINGS = tuple(_BY_NAME["snapping"]["choices"])
#: FFM texels per window for which weighting tables exist.
TABLE_M = tuple(_BY_NAME["M"]["choices"])
#: Texture wraps (a MipMap's, not a filter option).
WRAPS = tuple(_native.Wrap.__members__)

_PYTHON_TYPES = {"enum": str, "int": int, "float": float, "bool": bool}


# ---- Checking one value ---------------------------------------------------------------


def _range_text(f: dict) -> str:
    lo, hi = f["minimum"], f["maximum"]
    if lo is not None and hi is not None:
        return f"in {lo:g}..{hi:g}"
    return f">= {lo:g}" if lo is not None else f"<= {hi:g}"


def _check_range(f: dict, value) -> None:
    lo, hi = f["minimum"], f["maximum"]
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise OptionValueError(f"{f['name']} must be {_range_text(f)}, got {value}")


def check_choice(name: str, value, choices) -> str:
    """``value`` if it is one of the strings ``choices``; else
    :class:`OptionTypeError` (not a string) or :class:`OptionValueError`,
    naming ``name`` and the choices."""
    if not isinstance(value, str):
        raise OptionTypeError(f"{name} must be a string, one of {', '.join(choices)}; got {type(value).__name__}")
    if value not in choices:
        raise OptionValueError(f"{name} must be one of {', '.join(choices)}; got {value!r}")
    return value


def _enum(f: dict, value) -> str:
    return check_choice(f["name"], value, f["choices"])


def _int(f: dict, value) -> int:
    # bool is an Integral too, but True for M or threads is a mistake, not 1
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        one_of = f", one of {tuple(f['choices'])}" if f["choices"] else ""
        raise OptionTypeError(f"{f['name']} must be an int{one_of}; got {type(value).__name__}")
    value = int(value)
    if f["choices"] and value not in f["choices"]:
        raise OptionValueError(f"{f['name']} must be one of {tuple(f['choices'])}, got {value}")
    _check_range(f, value)
    return value


def _float(f: dict, value) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise OptionTypeError(f"{f['name']} must be a number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise OptionValueError(f"{f['name']} must be finite and {_range_text(f)}, got {value}")
    _check_range(f, value)
    return value


def _bool(f: dict, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise OptionTypeError(f"{f['name']} must be a bool, got {type(value).__name__}")
    return bool(value)


_CHECKS = {"enum": _enum, "int": _int, "float": _float, "bool": _bool}


def _unknown_names(names) -> str | None:
    """The message for those of ``names`` that are not fields, or None."""
    unknown = [n for n in names if n not in _BY_NAME]
    if not unknown:
        return None
    return (f"unknown filter option{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}; "
            f"the options are {', '.join(_BY_NAME)}")


def check_names(names) -> None:
    """Raises :class:`OptionTypeError` naming every one of ``names`` that is
    not a field of :class:`FilterOptions` (a TypeError, as Python's own for an
    unexpected keyword argument)."""
    message = _unknown_names(names)
    if message:
        raise OptionTypeError(message)


# ---- The value --------------------------------------------------------------------------


class _FilterOptionsMethods:
    """What every FilterOptions does beyond holding its fields."""

    def __post_init__(self) -> None:
        for f in FIELDS:
            value = _CHECKS[f["kind"]](f, getattr(self, f["name"]))
            object.__setattr__(self, f["name"], value)  # numpy scalars become Python ones

    def to_dict(self) -> dict:
        """Every field by name, as JSON-able Python values (str, int, float,
        bool), in struct order."""
        return {f["name"]: getattr(self, f["name"]) for f in FIELDS}

    @classmethod
    def from_dict(cls, data) -> "FilterOptions":
        """The options a :meth:`to_dict` dict (or any mapping of field names
        to values) gives; fields it leaves out take their defaults.

        Raises:
            OptionTypeError: ``data`` is not a mapping, or a value has the
                wrong type.
            OptionValueError: a key is not a field (named), or a value is out
                of range.
        """
        if not hasattr(data, "keys"):
            raise OptionTypeError(f"filter options must be a mapping of field names to values, got {type(data).__name__}")
        message = _unknown_names(data.keys())
        if message:  # a value error here: the data, not the call, is wrong
            raise OptionValueError(message)
        return cls(**data)

    def replace(self, **fields) -> "FilterOptions":
        """A copy with ``fields`` changed (checked as the constructor checks)."""
        check_names(fields)
        return dataclasses.replace(self, **fields)

    def to_native(self) -> "_native.FilterOptions":
        """The native struct with these values (enums as the bound enums)."""
        opt = _native.FilterOptions()
        for f in FIELDS:
            value = getattr(self, f["name"])
            setattr(opt, f["name"], _ENUMS[f["name"]].__members__[value] if f["kind"] == "enum" else value)
        return opt


def _field_doc(f: dict) -> str:
    allowed = ""
    if f["choices"]:
        allowed = f" One of: {', '.join(map(str, f['choices']))}."
    elif f["minimum"] is not None or f["maximum"] is not None:
        allowed = f" Range: {_range_text(f)}."
    return f"{f['doc']}{allowed} Default: {f['default']!r}."


def _class_doc() -> str:
    lines = [
        "The options of :func:`ffmip.filter`, as one frozen, checked value.",
        "",
        "Built from keyword arguments (every field has a default); a wrong type",
        "raises :class:`ffmip.OptionTypeError`, a wrong value",
        ":class:`ffmip.OptionValueError`, each naming the field. ``replace(**fields)``",
        "changes some, ``to_dict()`` / ``from_dict()`` serialise every field (as",
        "``stats.json`` does). Generated from ``addon/native/options.h``.",
        "",
        "Attributes:",
    ]
    for f in FIELDS:
        lines.append(f"    {f['name']} ({_PYTHON_TYPES[f['kind']].__name__}): {_field_doc(f)}")
    return "\n".join(lines) + "\n"


FilterOptions = dataclasses.make_dataclass(
    "FilterOptions",
    [
        (
            f["name"],
            _PYTHON_TYPES[f["kind"]],
            dataclasses.field(
                default=f["default"],
                metadata={k: f[k] for k in ("kind", "doc", "choices", "minimum", "maximum")},
            ),
        )
        for f in FIELDS
    ],
    bases=(_FilterOptionsMethods,),
    frozen=True,
)
FilterOptions.__module__ = __name__
FilterOptions.__doc__ = _class_doc()


def as_options(options=None, **fields) -> FilterOptions:
    """``options`` (a :class:`FilterOptions`, a mode name, or None for the
    defaults) with ``fields`` overriding it: how :func:`ffmip.filter` and the
    bake read their options."""
    if isinstance(options, FilterOptions):
        return options.replace(**fields) if fields else options
    if options is not None and not isinstance(options, str):
        raise OptionTypeError(f"options must be an ffmip.FilterOptions or a mode name, got {type(options).__name__}")
    # The checks cost a small batch's call more than its pixels did, so a
    # mode name's checked options are kept by what was given: each value by
    # its type and repr, which tell apart what equality does not (1 from
    # True, -0.0 from 0.0). A refusal raises and is not kept.
    key = (options, *((name, type(value), repr(value)) for name, value in fields.items()))
    checked = _CHECKED.get(key)
    if checked is None:
        checked = _checked(options, **fields)
        if len(_CHECKED) >= 256:
            _CHECKED.clear()
        _CHECKED[key] = checked
    return checked


_CHECKED: dict[tuple, FilterOptions] = {}


def _checked(mode: str | None, /, **fields) -> FilterOptions:
    check_names(fields)
    if mode is None:
        return FilterOptions(**fields)
    if "mode" in fields:
        raise OptionTypeError("mode given twice: as the options argument and as mode=")
    return FilterOptions(mode=mode, **fields)


# ---- Command line ---------------------------------------------------------------------


def flag(name: str) -> str:
    """The command-line flag of field ``name``: ``--isotropy-limit``."""
    return "--" + name.replace("_", "-")


def add_arguments(parser: argparse.ArgumentParser, exclude=()) -> None:
    """Adds one flag per field (but those in ``exclude``) to ``parser``, in an
    argument group: choices, type and help from the metadata, ``dest`` the
    field's name, default None (not given: see :func:`options_from_args`)."""
    check_names(exclude)
    group = parser.add_argument_group("filter options", "generated from ffmip.FilterOptions; default: its default")
    for f in FIELDS:
        if f["name"] in exclude:
            continue
        help_text = _field_doc(f).replace("%", "%%")  # argparse formats help with %
        kw = dict(dest=f["name"], default=None, help=help_text)
        if f["kind"] == "bool":
            group.add_argument(flag(f["name"]), action=argparse.BooleanOptionalAction, **kw)
            continue
        kw["type"] = {"enum": str, "int": int, "float": float}[f["kind"]]
        if f["choices"]:
            kw["choices"] = f["choices"]
        else:
            kw["metavar"] = f["kind"].upper()
        group.add_argument(flag(f["name"]), **kw)


def options_from_args(args: argparse.Namespace, base: FilterOptions | None = None) -> FilterOptions:
    """``base`` (default: the defaults) with every field that
    :func:`add_arguments` added and the command line gave."""
    given = {f["name"]: getattr(args, f["name"]) for f in FIELDS if getattr(args, f["name"], None) is not None}
    return (base or FilterOptions()).replace(**given)
