"""What every constitutive law provides, and the guards all regularised laws share.

A law is a frozen dataclass deriving from :class:`Material`: its fields are its parameters
(validated in ``__post_init__``, each raising :class:`~silo_dolfinx.errors.RangeError` with its
allowed range), and it returns its apparent viscosity mu(D_II, p) as UFL for the solver and as
numpy for tests and post-processing. The command-line flags of a law are generated from its
fields (:mod:`silo_dolfinx.cli`), so a new law is one module and one registration line in
:mod:`silo_dolfinx.materials`. Units: D_II in 1/s^2, p in kPa, mu in kPa s.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import ClassVar

import numpy as np
import ufl

from ..errors import RangeError

#: Elementary operations in UFL and in numpy, so that a law writes its formula once.
UFL_OPS = SimpleNamespace(
    sqrt=ufl.sqrt,
    exp=ufl.exp,
    ln=ufl.ln,
    maximum=ufl.max_value,
    minimum=ufl.min_value,
    where=ufl.conditional,
    gt=ufl.gt,
    lt=ufl.lt,
)
NUMPY_OPS = SimpleNamespace(
    sqrt=np.sqrt,
    exp=np.exp,
    ln=np.log,
    maximum=np.maximum,
    minimum=np.minimum,
    where=np.where,
    gt=np.greater,
    lt=np.less,
)
#: The measured range of each guard, name -> (low, high), bounds included: on the inertial flat
#: silo at refinement 2 (mu(I), and eq. 19 at gamma = 1e4) the guard at either bound moved no
#: qoi by more than 5 % against its vanishing limit (mu_min 1e-3: -34 %; docs/guards.md). The
#: mu(I) law uses it; eq. 19 has its own scale, 1/gamma (GrayStiles).
INERTIAL_GUARD_RANGES = {"mu_max": (1e2, 1e12), "mu_min": (0.0, 1e-4), "dii_floor": (0.0, 1e-2)}
#: The range of a law without measured ones: a cap up to where it was measured to converge.
GUARD_RANGES = {"mu_max": (0.0, 1e12)}
#: The guards' units, for the messages.
GUARD_UNITS = {"mu_max": "kPa s", "mu_min": "kPa s", "dii_floor": "1/s^2"}
#: How mu_max is applied: in series (smooth) or clipped (hard).
CAPS = ("smooth", "hard")
#: How mu_min is applied: clipped (hard) or added (smooth).
FLOORS = ("hard", "smooth")


def require(name: str, value: float, ok: bool, allowed: str) -> None:
    """Raise RangeError(name) unless ``ok`` and the value is a finite number."""
    if not (ok and isinstance(value, int | float) and math.isfinite(value)):
        raise RangeError(name, value, allowed)


@dataclass(frozen=True)
class Regularisation:
    """Guards at the singular points of a viscosity law; every one is a named, documented choice.

    Attributes:
        dii_floor: lower bound on D_II, 1/s^2. The laws divide by D_II, so rigid (plug) zones
            with D_II -> 0 would give mu -> infinity; D_II is replaced by max(D_II, dii_floor).
            Range (docs/guards.md): eq. 19 <= 1e-9 gamma^2, mu(I) <= 1e-2.
        mu_min: lower bound on mu, kPa s. Reached where the law's stress vanishes (eq. 19: p < c
            with cohesion, or p + c < 0; mu(I): p -> 0 at a free outlet): there the material
            offers only this residual viscosity. Range: eq. 19 <= 0.1 / gamma, mu(I) <= 1e-4.
        mu_max: upper bound on mu, kPa s. Caps the viscosity of nearly rigid zones so that the
            penalty alpha_e = zeta mu_e and the matrix conditioning stay bounded. Range: eq. 19
            >= 1e4 / gamma (default 1e4 / min(gamma, 1)), mu(I) >= 1e2; at most 1e12.
        cap: how mu_max is applied. smooth (default): mu_max in series,
            mu = mu_raw mu_max / (mu_raw + mu_max), smooth in mu_raw, so that Newton's method
            sees no kink where a cell turns rigid; on refined meshes the clipped variant stalls
            (silo r = 16, hopper r = 8, docs/solver_research.md). hard: min(mu_raw, mu_max), the
            earlier default. Both tend to the rigid-plastic limit as mu_max grows; the series
            form lowers mu by mu^2 / (mu + mu_max), i.e. 9 percent at mu = mu_max / 10.
        floor: how mu_min is applied. hard (default): max(mu, mu_min); smooth: mu + mu_min,
            without the kink where the law crosses the floor (the default of the mu(I) law,
            whose viscosity falls to the floor over whole regions: the free outlet and the
            free top, where p -> 0).
    """

    dii_floor: float = 1e-12
    mu_min: float = 1e-2
    mu_max: float = 1e4
    cap: str = "smooth"
    floor: str = "hard"

    def __post_init__(self):
        require("dii_floor", self.dii_floor, self.dii_floor > 0, "dii_floor > 0 (1/s^2)")
        require("mu_min", self.mu_min, self.mu_min > 0, "mu_min > 0 (kPa s)")
        require("mu_max", self.mu_max, self.mu_max > self.mu_min, "mu_max > mu_min (kPa s)")
        if self.cap not in CAPS:
            raise RangeError("cap", self.cap, " or ".join(repr(c) for c in CAPS))
        if self.floor not in FLOORS:
            raise RangeError("floor", self.floor, " or ".join(repr(c) for c in FLOORS))

    @property
    def rigid_viscosity(self) -> float:
        """Viscosity above which a cell counts as rigid (raw value >= mu_max), kPa s."""
        return 0.5 * self.mu_max if self.cap == "smooth" else 0.999 * self.mu_max

    def bound(self, mu, mu_min, mu_max, ops):
        """Mu_max (in series or clipped), then the floor mu_min (clipped or added); UFL or numpy."""
        mu = mu * mu_max / (mu + mu_max) if self.cap == "smooth" else ops.minimum(mu, mu_max)
        return mu + mu_min if self.floor == "smooth" else ops.maximum(mu, mu_min)

    def numbers(self) -> dict[str, float]:
        """The numeric guards by name (for a law's Constants)."""
        return {"dii_floor": self.dii_floor, "mu_min": self.mu_min, "mu_max": self.mu_max}


class Material(abc.ABC):
    """A constitutive law: the apparent viscosity mu(D_II, p) of S = 2 mu D, in kPa s.

    Subclasses are frozen dataclasses. Class attributes:

    - ``LAWS``: the ``--law`` names the class provides (a field ``law`` selects among several);
    - ``WALL_FIELDS``: fields the wall layer may set apart (flags ``--<field>-wall``); the
      wall-layer material is the bulk one with those replaced (:meth:`for_wall`);
    - ``OPTION_DEFAULTS``: the law's own defaults of shared options (guards, numerics, Newton
      options as ``newton_<field>``), by their flat key (:func:`silo_dolfinx.cases.case_scene`).
    """

    LAWS: ClassVar[tuple[str, ...]] = ()
    WALL_FIELDS: ClassVar[tuple[str, ...]] = ()
    #: Shared options whose defaults differ for this law, by flat key.
    OPTION_DEFAULTS: ClassVar[dict] = {}

    @property
    def law(self) -> str:
        """The ``--law`` name of this material."""
        return self.LAWS[0]

    @property
    def nonlinear(self) -> bool:
        """True if the viscosity depends on the flow."""
        return True

    def guard_ranges(self, inertia: bool) -> dict[str, tuple[float, float]]:
        """The measured range of each guard: name -> (low, high), bounds included."""
        return dict(GUARD_RANGES)

    @classmethod
    def guard_defaults(cls, params: dict) -> dict[str, float]:
        """Regularisation's defaults moved inside the law's ranges without inertia (by name).

        Empty when the parameters do not make a law: its own check then names the flag.
        """
        try:
            ranges = cls(**params).guard_ranges(inertia=False)
        except (ValueError, TypeError):
            return {}
        reg = Regularisation()
        return {k: min(max(getattr(reg, k), lo), hi) for k, (lo, hi) in ranges.items()}

    def check_guards(self, inertia: bool) -> None:
        """Raise RangeError (naming the flag) for a guard outside :meth:`guard_ranges`.

        A guard outside its range sets the answer instead of the law (docs/guards.md).
        """
        if self.guards is None:
            return
        for name, (low, high) in self.guard_ranges(inertia).items():
            value = getattr(self.guards, name)
            if not low <= value <= high:
                lower = f"{low:g} <= " if low > 0 else ""
                raise RangeError(
                    name,
                    value,
                    f"{lower}{name} <= {high:g} {GUARD_UNITS[name]}{self.guard_note(inertia)}: "
                    "beyond, the guard, not the law, sets the answer (docs/guards.md)",
                )

    def guard_note(self, inertia: bool) -> str:
        """What the ranges of :meth:`guard_ranges` depend on, for the message."""
        return ""

    @property
    def guards(self) -> Regularisation | None:
        """The guards of the law (None for a constant viscosity)."""
        return getattr(self, "reg", None)

    @property
    def bounds(self) -> tuple[float, float]:
        """Smallest and largest viscosity the law can take, kPa s."""
        return self.guards.mu_min, self.guards.mu_max

    @property
    def rigid_viscosity(self) -> float | None:
        """Viscosity from which a cell counts as rigid (at the cap), kPa s; None if no cap."""
        return self.guards.rigid_viscosity if self.guards else None

    @property
    def default_cell_mean(self) -> str:
        """The eq. 52 cell mean of ``--cell-mean auto`` (see ``cell_law.resolve_cell_mean``)."""
        return "geometric"

    @property
    def density(self) -> float | None:
        """The bulk density the law fixes, kg/m^3 (None: the scene's ``--rho``)."""
        return None

    @property
    def friction_angle_deg(self) -> float:
        """The quasi-static internal friction angle, degrees (for EN 1991-4 and Jenike)."""
        raise ValueError(f"{type(self).__name__} has no friction angle (needed by EN 1991-4)")

    @property
    def ellipticity_remedy(self) -> str | None:
        """The option that makes the ill-posed states of this law elliptic (None: none needed)."""
        return None

    @property
    def ill_posed_advice(self) -> str:
        """What to tell a user whose run has ill-posed cells with this law."""
        return (
            self.ellipticity_remedy or "such states lie outside the ranges the law was checked on"
        )

    def wellposedness_record(self) -> dict:
        """How the law treats ellipticity, for ``summary.json`` (``law`` and its margin)."""
        return {"law": self.law, "margin": None}

    @property
    def uniqueness(self) -> str | None:
        """Why a solve may have reached one of several discrete solutions; None: none found."""
        return None

    def constants(self, mesh) -> SimpleNamespace | None:
        """The numeric parameters as dolfinx Constants on ``mesh`` (forms compiled once)."""
        from dolfinx import fem

        return SimpleNamespace(
            **{k: fem.Constant(mesh, float(v)) for k, v in self.numbers().items()}
        )

    def numbers(self) -> dict[str, float]:
        """The numeric parameters the viscosity formula reads, by name."""
        return {}

    @abc.abstractmethod
    def viscosity(self, dii, p, q=None, kinematics: str = "plane") -> ufl.core.expr.Expr:
        """The apparent viscosity as UFL, kPa s.

        Args:
            dii: D_II, 1/s^2.
            p: pressure, kPa.
            q: parameters to use instead of this material's numbers, e.g. from
                :meth:`constants`.
            kinematics: ``"plane"``, ``"axisymmetric"`` or ``"3d"`` (a law may keep its ellipticity
                margin over the strain directions of that scene kind).
        """

    @abc.abstractmethod
    def viscosity_numpy(self, dii, p, kinematics: str = "plane") -> np.ndarray:
        """The same law in numpy, identical to :meth:`viscosity`."""

    def with_guards(self, **changes) -> Material:
        """This law with some of its guards replaced (e.g. ``mu_max``); itself if it has none."""
        if self.guards is None:
            return self
        return dataclasses.replace(self, reg=dataclasses.replace(self.guards, **changes))

    def for_wall(self, **given) -> Material:
        """The wall-layer material: this one with the :attr:`WALL_FIELDS` given replaced.

        ``given`` maps a wall field to its value (None: the bulk's). A value out of range is
        reported under its wall name (``phi_wall``), not the bulk's.
        """
        changes = {k: v for k, v in given.items() if v is not None}
        unknown = set(changes) - set(self.WALL_FIELDS)
        if unknown:
            raise ValueError(f"{type(self).__name__} has no wall parameter(s) {sorted(unknown)}")
        try:
            return dataclasses.replace(self, **changes)
        except RangeError as exc:  # name the wall's own parameter (flag --<field>-wall)
            if exc.name in self.WALL_FIELDS:
                raise exc.renamed(f"{exc.name}_wall") from None
            raise
