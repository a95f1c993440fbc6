"""Ellipticity of the steady incompressible flow law: the criterion and its per-point indicator.

A law S = 2 mu(D_II, p) D, linearised at a flowing state with unit strain direction n = D / |D|,
has three numbers that decide whether the steady (u, p) equations stay elliptic
(docs/wellposedness.md derives it):

- the ratio r = nu_t / nu of tangent to secant viscosity, nu = tau / gdot, nu_t = d tau / d gdot,
  with the engineering shear rate gdot = 2 sqrt(D_II) and tau = mu gdot = sqrt(S_II);
- the pressure sensitivity beta' = d tau / d p (dimensionless);
- in an axisymmetric scene, the hoop share n_33 of the strain direction.

With c = cos of the angle between the in-plane strain direction and the wave vector, and
b = sqrt(1 - 3/2 n_33^2) the in-plane deviatoric share, the principal symbol of the linearised
operator is singular for some wave vector iff, for some c in [-1, 1],

    q(c) = 1 - (1 - r) b^2 (1 - c^2) - beta' (b c - n_33 / sqrt 2)  <=  0.

A hoop stretching (n_33 > 0, with beta' > 0) makes a state more elliptic, a hoop shortening
less. Plane scenes have n_33 = 0, and the criterion reduces to beta'^2 >= 4 r (1 - r) for
r <= 1/2 (beta' >= 1 above). The smallest |beta'| at which the symbol is singular is
beta_crit(r, n_33); the indicator of a point is beta'^2 / beta_crit^2 - 1: negative where the law
is elliptic, positive where it is not. Over all strain directions an axisymmetric state is
ill-posed as soon as beta'^2 >= 3 r (1 - r) (r <= 1/2), so the worst-case constant is 4 in a
plane scene and 3 in an axisymmetric one (:data:`KAPPA`).

A general 3D strain state, with wave vectors in every direction, is the axisymmetric criterion
with n_33 the middle principal value of n (:func:`middle_principal_share`): the symbol is
singular at a unit k iff 1 - 2 (1 - r) (|n k|^2 - (k.n k)^2) - sqrt 2 beta' k.n k = 0, which
depends on k only through the means of the principal values and of their squares; for r <= 1 the
worst k lies in the plane of the largest and the smallest principal directions, where this is
q(c) with the middle one as the "hoop" (docs/wellposedness.md). The middle value spans
[-1/sqrt 6, 1/sqrt 6], which holds the axisymmetric worst case: KAPPA is 3 in 3D too.
"""

from __future__ import annotations

import math

import numpy as np

#: Worst case over strain directions, r <= 1/2: ill-posed iff beta'^2 >= KAPPA r (1 - r).
KAPPA = {"plane": 4.0, "axisymmetric": 3.0, "3d": 3.0}
#: The range of the hoop share over which the worst case is taken: any in an axisymmetric scene,
#: the middle principal value of a unit deviatoric direction in 3D.
HOOP_RANGE = {"axisymmetric": math.sqrt(2.0 / 3.0), "3d": 1.0 / math.sqrt(6.0)}


def kappa(kinematics: str) -> float:
    """The worst-case constant KAPPA of a scene kind: the one place it is chosen.

    Raises:
        ValueError: for a kind whose constant has not been derived.
    """
    try:
        return KAPPA[kinematics]
    except KeyError:
        raise ValueError(
            f"no ellipticity constant for kinematics {kinematics!r}: derived for {list(KAPPA)}"
        ) from None


def critical_sensitivity(r, n33=0.0) -> np.ndarray:
    """Beta_crit: the smallest beta' >= 0 at which the symbol of the state is singular.

    Args:
        r: tangent-to-secant viscosity ratio (>= 0).
        n33: hoop component of the unit strain direction, signed as for beta' >= 0 (0 in a
            plane scene; for beta' < 0 pass -n33).

    Returns:
        min over c in [0, 1] with L(c) > 0 of (1 - a (1 - c^2)) / L(c), a = (1 - r) b^2,
        L(c) = b c + e, e = -n33 / sqrt 2.
    """
    r = np.asarray(r, dtype=float)
    n33 = np.asarray(n33, dtype=float)
    e = -n33 / math.sqrt(2.0)
    b = np.sqrt(np.clip(1.0 - 1.5 * n33**2, 0.0, 1.0))
    a = (1.0 - r) * b**2

    def ratio(c):
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(b * c + e > 0, (1.0 - a * (1.0 - c**2)) / (b * c + e), np.inf)

    # Stationary point of the ratio: a b c^2 + 2 a e c - b (1 - a) = 0 (a > 0), else endpoints.
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = np.sqrt(np.maximum(a**2 * e**2 + a * b**2 * (1.0 - a), 0.0))
        star = np.where(a * b > 0, (disc - a * e) / (a * b), 1.0)
    star = np.clip(np.nan_to_num(star, nan=1.0), 0.0, 1.0)
    return np.minimum.reduce([ratio(np.ones_like(star)), ratio(star), ratio(np.zeros_like(star))])


def worst_critical_sensitivity(r, kinematics: str) -> np.ndarray:
    """Beta_crit over every strain direction of a scene kind (the hoop share over its range).

    For r <= 1/2 this is sqrt(KAPPA r (1 - r)); above, the plane value is 1 and the
    axisymmetric and 3D one sqrt(3)/2.
    """
    r = np.asarray(r, dtype=float)
    if kinematics == "plane":
        return critical_sensitivity(r)
    end = HOOP_RANGE[kinematics]
    n33 = np.linspace(-end, end, 513)
    return np.min([critical_sensitivity(r, v) for v in n33], axis=0)


def middle_principal_share(strain: np.ndarray) -> np.ndarray:
    """The middle principal value of the unit deviatoric strain direction: a 3D state's n_33.

    Args:
        strain: rate(s) of deformation, shape (..., 3, 3), 1/s (the trace is removed).

    Returns:
        The middle eigenvalue of dev(D) / |dev(D)|, in [-1/sqrt 6, 1/sqrt 6] (0 for D = 0).
    """
    d = np.asarray(strain, dtype=float)
    dev = d - np.trace(d, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3.0
    norm = np.sqrt(np.sum(dev * dev, axis=(-2, -1)))
    values = np.linalg.eigvalsh(dev)[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(norm > 0, values / norm, 0.0)


def indicator(r, beta, n33=0.0) -> np.ndarray:
    """Beta'^2 / beta_crit^2 - 1 at each point: < 0 elliptic, >= 0 ill-posed."""
    beta = np.asarray(beta, dtype=float)
    crit = critical_sensitivity(r, np.where(beta < 0, -1.0, 1.0) * np.asarray(n33, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(crit > 0, (beta / crit) ** 2 - 1.0, np.inf)
