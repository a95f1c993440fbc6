"""Constitutive laws, one module each, behind the interface of :class:`base.Material`.

``REGISTRY`` lists the laws a scene can be built with (``--law``); each law's command-line
flags are generated from its dataclass fields. Adding a law is its module and one line here.
"""

from __future__ import annotations

from .base import CAPS, Material, Regularisation
from .gray_stiles import GrayStiles
from .mu_i import MuI
from .newtonian import Newtonian

#: The laws selectable with ``--law``: each class provides the names in its ``LAWS``.
REGISTRY: list[type[Material]] = [GrayStiles, MuI]


def law_names() -> tuple[str, ...]:
    """Every ``--law`` name, in registration order."""
    return tuple(name for cls in REGISTRY for name in cls.LAWS)


def law_class(name: str) -> type[Material]:
    """The registered class that provides ``--law name``.

    Raises:
        ValueError (RangeError naming --law) for an unknown name.
    """
    for cls in REGISTRY:
        if name in cls.LAWS:
            return cls
    from ..errors import RangeError

    raise RangeError("law", name, "one of " + ", ".join(law_names()))


__all__ = [
    "CAPS",
    "REGISTRY",
    "GrayStiles",
    "Material",
    "MuI",
    "Newtonian",
    "Regularisation",
    "law_class",
    "law_names",
]
