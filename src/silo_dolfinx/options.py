"""Command-line options generated from the dataclasses that hold the parameters.

Every field of a parameter dataclass becomes a flag, typed by its annotation, described by the
``Attributes:`` entry of the class's Google docstring and with the choices of :data:`CHOICES`
(or of the field's ``metadata["choices"]``). The laws' flags come from their own dataclasses
(:func:`add_law_options`), so a newly registered law brings its flags with it.
"""

from __future__ import annotations

import argparse
import dataclasses
import re

from .forms.kinematics import KINDS
from .materials import CAPS, REGISTRY, law_names
from .materials.base import FLOORS
from .newton_options import LINE_SEARCHES, STEP_LIMITS, STEPS
from .scene import CELL_MEANS, CONTINUATIONS, PRESSURE_ELEMENTS, SOLVERS, VISCOSITIES

#: Choices of the str-valued dataclass fields that have a fixed set.
CHOICES = {
    "cap": CAPS,
    "floor": FLOORS,
    "solver": SOLVERS,
    "cell_mean": CELL_MEANS,
    "step": STEPS,
    "step_limit": STEP_LIMITS,
    "line_search": LINE_SEARCHES,
    "viscosity": VISCOSITIES,
    "continuation": CONTINUATIONS,
    "kinematics": KINDS,
    "pressure_element": PRESSURE_ELEMENTS,
}


def on_off(text: str) -> bool:
    """An on/off flag value as a bool."""
    if text not in ("on", "off"):
        raise argparse.ArgumentTypeError(f"expected on or off, got {text!r}")
    return text == "on"


_TYPES = {"float": float, "int": int, "str": str, "bool": on_off}


def attribute_help(cls) -> dict[str, str]:
    """The ``Attributes:`` descriptions of a dataclass's (and its bases') Google docstrings."""
    docs = [c.__doc__ for c in cls.__mro__[::-1] if c.__doc__ and "Attributes:" in c.__doc__]
    text = "".join(d.split("Attributes:", 1)[1] for d in docs)
    found = re.findall(r"^\s{8}(\w+): (.+?)(?=^\s{8}\w+: |\Z)", text, re.M | re.S)
    out = {}
    for name, desc in found:  # plain text: no reST roles or literals; % is argparse's
        desc = " ".join(desc.split())
        # a cross-reference names code, not an option: dropped with its "(see ...)"
        desc = re.sub(r"\s*\((?:see )?:\w+:`[^`]+`\)|;? see :\w+:`[^`]+`|:\w+:`[^`]+`", "", desc)
        desc = re.sub(r",\s*\)", ")", desc)
        out[name] = desc.replace("``", "").replace('"', "").replace("%", "%%")
    return out


def add_dataclass_options(
    group,
    cls,
    dest: str,
    flag=None,
    skip: tuple[str, ...] = (),
    defaults: dict | None = None,
    suppress: bool = False,
) -> None:
    """One option per field of a dataclass, typed, defaulted and described from its docstring.

    Args:
        group: the argument group.
        cls: the dataclass.
        dest: prefix of the parsed names (``geo_``, ``reg_``, ...).
        flag: field name -> flag (default ``--`` and the name with dashes).
        skip: fields without an option.
        defaults: defaults other than the dataclass's (shown in the help).
        suppress: leave the option out of the parsed namespace unless it is given (the
            defaults then come from elsewhere, e.g. a case: they are only shown).
    """
    described, defaults = attribute_help(cls), defaults or {}
    for fld in dataclasses.fields(cls):
        name = fld.name
        if name in skip:
            continue
        default = defaults.get(name, fld.default)
        if default is dataclasses.MISSING:
            default = None
        kind = _TYPES.get(str(fld.type), type(default))
        text = described.get(name, name)
        if suppress and default is not None:
            text += f" (default: {default})"
        elif default is None and fld.default not in (None, dataclasses.MISSING):
            text += f" (default {fld.default})"
        choices = fld.metadata.get("choices", CHOICES.get(name))
        if kind is on_off and isinstance(default, bool):
            text = text.replace(f"(default: {default})", f"(default: {'on' if default else 'off'})")
        group.add_argument(
            flag(name) if flag else "--" + name.replace("_", "-"),
            dest=dest + name,
            metavar="{on,off}" if kind is on_off else None if choices else name.upper(),
            type=kind,
            choices=choices,
            default=argparse.SUPPRESS if suppress else default,
            help=text,
        )


def add_law_options(parser, law: str, defaults: dict[type, dict]) -> None:
    """``--law`` and one group of flags per registered law (``mat_<field>`` in the namespace).

    Args:
        parser: the case's parser.
        law: the case's default law.
        defaults: the case's defaults per law class (shown in the help of that law's flags).
    """
    parser.add_argument(
        "--law",
        dest="mat_law",
        choices=law_names(),
        default=argparse.SUPPRESS,
        help=f"the constitutive law (default {law}); each law has its own flags below",
    )
    for cls in REGISTRY:
        group = parser.add_argument_group(
            f"law {' or '.join(cls.LAWS)} ({cls.__name__}; flags of this law only)"
        )
        own = defaults.get(cls, {})
        add_dataclass_options(group, cls, "mat_", skip=("reg", "law"), defaults=own, suppress=True)
        described = attribute_help(cls)
        types = {f.name: _TYPES.get(str(f.type), float) for f in dataclasses.fields(cls)}
        for name in cls.WALL_FIELDS:
            default = own.get(f"{name}_wall")
            group.add_argument(
                f"--{name.replace('_', '-')}-wall",
                dest=f"mat_{name}_wall",
                type=types[name],
                default=argparse.SUPPRESS,
                metavar=f"{name.upper()}_WALL",
                help=f"the wall layer's {name}: {described.get(name, name)} (default "
                + (f"{default})" if default is not None else "the bulk's)"),
            )
