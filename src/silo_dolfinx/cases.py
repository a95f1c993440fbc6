"""The named cases (the paper's two of Sec. 5) as scenes, with any parameter overridden.

A case fixes a geometry class, the kinematics, the density and the law, and default values for
the parameters of its law. :func:`case_scene` takes flat keyword overrides, the names of the
command-line flags with underscores: the law's own fields (and ``<field>_wall`` for the wall
layer), the guards of :class:`~silo_dolfinx.materials.Regularisation`, the numerics, the Newton
options as ``newton_<field>``, the geometry fields, and ``kinematics``, ``rho``, ``g`` and
``inertia``.
Units: m, kPa, s, degrees; density in kg/m^3.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from .errors import RangeError
from .materials import REGISTRY, GrayStiles, Material, Regularisation, law_class
from .materials.mu_i import GLASS_BEADS
from .meshes import FlatSiloGeometry, HopperGeometry, SiloGeometry
from .meshes.circular import CircularGeometry
from .meshes.rectangular import RectangularGeometry
from .newton_options import NewtonOptions
from .scene import ZETA_RANGE, Numerics, Scene


@dataclass(frozen=True)
class Case:
    """A named scene: geometry class, kinematics, density, law and its parameter defaults.

    Attributes:
        geometry: the geometry dataclass.
        kinematics: ``"plane"`` or ``"axisymmetric"`` (``--kinematics 3d``: geometry_3d).
        density: bulk density, kg/m^3 (for laws that do not fix it).
        law: the default ``--law``.
        material: default parameters per law class (fields and ``<field>_wall``).
        description: one line for ``--help``.
        inertia: the default of ``--inertia``.
        geometry_3d: the geometry dataclass of ``--kinematics 3d`` (None: no 3D scene).
    """

    geometry: type
    kinematics: str
    density: float
    law: str
    material: dict[type, dict] = field(default_factory=dict)
    description: str = ""
    inertia: bool = False
    geometry_3d: type | None = None

    def geometry_class(self, kinematics: str) -> type:
        """The geometry dataclass of a kinematics (RangeError: no 3D scene for this case)."""
        if kinematics != "3d":
            return self.geometry
        if self.geometry_3d is None:
            raise RangeError(
                "kinematics", "3d", "plane or axisymmetric for this case (3D: silo and hopper)"
            )
        return self.geometry_3d

    def only_3d(self) -> tuple[str, ...]:
        """The geometry fields of the 3D scene alone (``--eccentricity``, ``--depth``, ...)."""
        if self.geometry_3d is None:
            return ()
        own = {f.name for f in dataclasses.fields(self.geometry)}
        return tuple(f.name for f in dataclasses.fields(self.geometry_3d) if f.name not in own)


#: The paper's Sec. 5 cases (hopper density as printed in the paper), and a flat-bottomed silo.
CASES = {
    "silo": Case(
        SiloGeometry,
        "plane",
        1623.0,
        "wellposed",
        {GrayStiles: dict(phi=33.0, phi_wall=33.0, m=0.65, gamma=1.0)},
        "the paper's plane silo (Sec. 5.1): a bin over a wedge hopper",
        geometry_3d=RectangularGeometry,
    ),
    "hopper": Case(
        HopperGeometry,
        "axisymmetric",
        150.0,
        "wellposed",
        {GrayStiles: dict(phi=25.0, phi_wall=15.0, m=1.5, gamma=1.0)},
        "the paper's axisymmetric conical hopper (Sec. 5.2)",
        geometry_3d=CircularGeometry,
    ),
    "flat": Case(
        FlatSiloGeometry,
        "axisymmetric",
        GLASS_BEADS["solid_fraction"] * GLASS_BEADS["rho_s"],
        "mu-i",
        # the Gray-Stiles law with the beads' static friction: tau = sin(phi) p for m = 1
        {GrayStiles: dict(phi=math.degrees(math.asin(GLASS_BEADS["mu_s"])), m=1.0, gamma=1.0)},
        "a flat-bottomed silo with the orifice in its floor (glass beads, mu(I), inertia)",
        inertia=True,
    ),
}
#: Keys of the scene itself and the Scene field each sets.
SCENE_KEYS = {
    "kinematics": "kinematics",
    "rho": "density",
    "g": "gravity",
    "inertia": "inertia",
    "top_pressure": "top_pressure",
    "wall_friction": "wall_friction",
    "slip_velocity": "slip_velocity",
}
REGULARISATION_KEYS = tuple(f.name for f in dataclasses.fields(Regularisation))
NUMERICS_KEYS = tuple(f.name for f in dataclasses.fields(Numerics))
#: Newton options as flat keys: ``newton_<field>`` (e.g. ``newton_step="direct"``).
NEWTON_KEYS = tuple(f"newton_{f.name}" for f in dataclasses.fields(NewtonOptions))


def material_keys(cls: type[Material]) -> tuple[str, ...]:
    """The flat keys of a law's parameters: its fields (not ``reg``, ``law``) and wall fields."""
    own = tuple(f.name for f in dataclasses.fields(cls) if f.name not in ("reg", "law"))
    return own + tuple(f"{name}_wall" for name in cls.WALL_FIELDS)


def case_scene(case: str, geometry=None, **overrides) -> Scene:
    """The scene of ``case`` with parameters overridden (keys: see the module docstring).

    Args:
        case: a key of :data:`CASES` (``"silo"``: plane, ``"hopper"``: axisymmetric, ``"flat"``:
            a flat-bottomed silo, mu(I) with inertia).
        geometry: a geometry (or .msh path) instead of the case's default geometry.
        **overrides: flat parameter keys and their values.

    Raises:
        RangeError: a parameter out of range (naming its flag).
        ValueError: an unknown key, or a key of another law than the one chosen.
    """
    if case not in CASES:
        raise RangeError("case", case, f"one of {sorted(CASES)}")
    c = CASES[case]
    law = overrides.pop("law", c.law)
    cls = law_class(law)
    kinematics = overrides.get("kinematics", c.kinematics)
    geometry_class = c.geometry_class(kinematics)
    geo_keys = {f.name for f in dataclasses.fields(geometry_class)}
    misplaced = sorted(set(overrides) & set(c.only_3d()) - geo_keys)
    if misplaced:
        flags = ", ".join("--" + k.replace("_", "-") for k in misplaced)
        raise ValueError(f"{flags}: a parameter of the 3D scene (--kinematics 3d) only")
    mine = set(material_keys(cls))
    known = mine | set(SCENE_KEYS) | set(REGULARISATION_KEYS) | set(NUMERICS_KEYS)
    unknown = set(overrides) - known - set(NEWTON_KEYS) - geo_keys
    for other in REGISTRY:
        foreign = sorted(unknown & set(material_keys(other)))
        if foreign:
            flags = ", ".join("--" + k.replace("_", "-") for k in foreign)
            raise ValueError(
                f"{flags}: a parameter of --law {' or '.join(other.LAWS)}, not of --law {law}"
            )
    if unknown:
        raise ValueError(f"unknown parameter(s) {sorted(unknown)} for case {case!r}")
    overrides = {**cls.OPTION_DEFAULTS, **overrides}
    bulk, wall = _materials(cls, law, c.material.get(cls, {}), overrides)
    if geometry is None:
        geometry = geometry_class(**{k: v for k, v in overrides.items() if k in geo_keys})
    scene = {SCENE_KEYS[k]: v for k, v in overrides.items() if k in SCENE_KEYS}
    if bulk.density is not None:
        if "density" in scene:
            raise ValueError(f"--rho cannot be given with --law {law}: the law fixes the density")
        scene["density"] = bulk.density
    scene = {"kinematics": c.kinematics, "density": c.density, "inertia": c.inertia, **scene}
    numerics = _numerics(overrides)
    low, high = ZETA_RANGE
    if not low <= numerics.zeta <= high:
        raise RangeError("zeta", numerics.zeta, f"{low:g} <= zeta <= {high:g}")
    return Scene(case, geometry=geometry, bulk=bulk, wall=wall, numerics=numerics, **scene)


def _materials(cls, law: str, defaults: dict, overrides: dict) -> tuple[Material, Material]:
    """The bulk and wall-layer materials of a law from its defaults and the overrides."""
    params = {**defaults, **{k: v for k, v in overrides.items() if k in material_keys(cls)}}
    wall = {name: params.pop(f"{name}_wall", None) for name in cls.WALL_FIELDS}
    guards = {k: v for k, v in overrides.items() if k in REGULARISATION_KEYS}
    reg = Regularisation(**{**cls.guard_defaults(params), **guards})
    names = {f.name for f in dataclasses.fields(cls)}
    extra = {"law": law} if "law" in names else {}
    bulk = cls(**params, **extra, reg=reg) if "reg" in names else cls(**params, **extra)
    return bulk, bulk.for_wall(**wall)


def _numerics(overrides: dict) -> Numerics:
    """The numerics of the overrides (Newton options as ``newton_<field>``)."""
    num = {k: v for k, v in overrides.items() if k in NUMERICS_KEYS}
    newton = {k[7:]: v for k, v in overrides.items() if k in NEWTON_KEYS}
    if newton:
        num["newton"] = dataclasses.replace(num.get("newton", NewtonOptions()), **newton)
    return Numerics(**num)
