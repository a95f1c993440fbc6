"""The paper's two cases (Sec. 5) as scenes, with any parameter overridden.

Units: m, kPa, s, degrees; density in kg/m^3.
"""

from __future__ import annotations

import dataclasses

from .material import GrayStiles, Regularisation
from .meshes import HopperGeometry, SiloGeometry
from .scene import Numerics, Scene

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


def paper_scene(case: str, geometry=None, **overrides) -> Scene:
    """The scene of the paper's ``case`` ("silo" or "hopper") with parameters overridden.

    Args:
        case: ``"silo"`` (plane) or ``"hopper"`` (axisymmetric).
        geometry: a geometry (or .msh path) instead of the case's default geometry.
        **overrides: material keys (phi, phi_wall, m, gamma, c, c_wall, rho, g, kinematics),
            regularisation keys (dii_floor, mu_min, mu_max, cap, law, margin), numerics keys
            (zeta, epsilon, mu0, max_iterations, solver, rtol, atol, cell_mean, petsc_options)
            and geometry keys.
    """
    if case not in CASE_DEFAULTS:
        raise ValueError(f"case = {case!r} is out of range: allowed {sorted(CASE_DEFAULTS)}")
    d = dict(CASE_DEFAULTS[case])
    geo_keys = {f.name for f in dataclasses.fields(GEOMETRY[case])}
    unknown = (
        set(overrides)
        - set(MATERIAL_KEYS)
        - set(REGULARISATION_KEYS)
        - set(NUMERICS_KEYS)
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
    except ValueError as exc:  # name the wall's own parameters, not the bulk's
        text = str(exc)
        for bulk_name, wall_name in (("phi =", "phi_wall ="), ("c =", "c_wall =")):
            if text.startswith(bulk_name):
                text = wall_name + text[len(bulk_name) :].replace(
                    f"< {bulk_name[:-2]} <", f"< {wall_name[:-2]} <"
                )
        raise ValueError(text) from None
    numerics = Numerics(**{k: v for k, v in overrides.items() if k in NUMERICS_KEYS})
    return Scene(case, d["kinematics"], geometry, bulk, wall, d["rho"], d.get("g", 9.81), numerics)
