"""The paper's two cases (Sec. 5) as scenes, with any parameter overridden.

Units: m, kPa, s, degrees; density in kg/m^3.
"""

from __future__ import annotations

import dataclasses

from .errors import RangeError
from .material import GrayStiles, Regularisation
from .meshes import HopperGeometry, SiloGeometry
from .scene import NewtonOptions, Numerics, Scene

#: Paper Sec. 5 material defaults of each case (hopper density as printed in the paper).
CASE_DEFAULTS = {
    "silo": dict(phi=33.0, phi_wall=33.0, m=0.65, gamma=1.0, c=0.0, rho=1623.0, kinematics="plane"),
    "hopper": dict(
        phi=25.0, phi_wall=15.0, m=1.5, gamma=1.0, c=0.0, rho=150.0, kinematics="axisymmetric"
    ),
}
GEOMETRY = {"silo": SiloGeometry, "hopper": HopperGeometry}
MATERIAL_KEYS = ("phi", "phi_wall", "m", "gamma", "c", "c_wall", "rho", "kinematics", "g")
REGULARISATION_KEYS = tuple(f.name for f in dataclasses.fields(Regularisation))
NUMERICS_KEYS = tuple(f.name for f in dataclasses.fields(Numerics))
#: Newton options as flat keys: ``newton_<field>`` (e.g. ``newton_step="direct"``).
NEWTON_KEYS = tuple(f"newton_{f.name}" for f in dataclasses.fields(NewtonOptions))


def paper_scene(case: str, geometry=None, **overrides) -> Scene:
    """The scene of the paper's ``case`` ("silo" or "hopper") with parameters overridden.

    Args:
        case: ``"silo"`` (plane) or ``"hopper"`` (axisymmetric).
        geometry: a geometry (or .msh path) instead of the case's default geometry.
        **overrides: material keys (phi, phi_wall, m, gamma, c, c_wall, rho, g, kinematics),
            regularisation keys (dii_floor, mu_min, mu_max, cap, law, margin), numerics keys
            (zeta, epsilon, mu0, max_iterations, solver, rtol, atol, cell_mean, viscosity, newton,
            petsc_options), Newton options as ``newton_<field>`` and geometry keys.
    """
    if case not in CASE_DEFAULTS:
        raise RangeError("case", case, f"one of {sorted(CASE_DEFAULTS)}")
    d = dict(CASE_DEFAULTS[case])
    geo_keys = {f.name for f in dataclasses.fields(GEOMETRY[case])}
    unknown = (
        set(overrides)
        - set(MATERIAL_KEYS)
        - set(REGULARISATION_KEYS)
        - set(NUMERICS_KEYS)
        - set(NEWTON_KEYS)
        - geo_keys
    )
    if unknown:
        raise ValueError(f"unknown parameter(s) {sorted(unknown)} for case {case!r}")
    d.update({k: v for k, v in overrides.items() if k in MATERIAL_KEYS})
    reg = Regularisation(**{k: v for k, v in overrides.items() if k in REGULARISATION_KEYS})
    if geometry is None:
        geometry = GEOMETRY[case](**{k: v for k, v in overrides.items() if k in geo_keys})
    bulk = GrayStiles(d["phi"], d["m"], d["gamma"], d["c"], reg)
    try:
        wall = GrayStiles(d["phi_wall"], d["m"], d["gamma"], d.get("c_wall", d["c"]), reg)
    except RangeError as exc:  # name the wall's own parameters, not the bulk's
        own = {"phi": "phi_wall", "c": "c_wall"}.get(exc.name)
        if own is None:
            raise
        raise exc.renamed(own) from None
    num = {k: v for k, v in overrides.items() if k in NUMERICS_KEYS}
    newton = {k[7:]: v for k, v in overrides.items() if k in NEWTON_KEYS}
    if newton:
        num["newton"] = dataclasses.replace(num.get("newton", NewtonOptions()), **newton)
    numerics = Numerics(**num)
    return Scene(case, d["kinematics"], geometry, bulk, wall, d["rho"], d.get("g", 9.81), numerics)
