"""The error the viscosity cap mu_max puts into a run's qoi, measured (``--cap-check on``).

The series cap mu = mu_raw mu_max / (mu_raw + mu_max) lowers the viscosity everywhere by the
factor 1 - mu / mu_max, rigid or not, so the qoi depend on mu_max although no error bar shows
it. Measured at refinement 2 (docs/guards.md): from mu_max = 1e4 to 1e5, 1e6, 1e7 kPa s the
hopper's peak wall stress goes 1.942, 1.813, 1.799, 1.798 kPa (the default's is 8 % high) and
its discharge 1.9 % high; the silo's peak 22.94, 22.82, 22.74, 22.69 kPa. The check solves the
run's scene once more with every law's mu_max FACTOR times larger, from mu0 on the same mesh,
and reports each qoi's change: for the hopper that change is 89 % of the error to the
rigid-plastic limit, for the silo, whose rigid zones keep drifting, half of the distance to
its value at 1e7, so less of the error.
Units: those of each qoi.
"""

from __future__ import annotations

import dataclasses

from mpi4py import MPI

from .errors import RangeError
from .scene import Scene
from .simulation import RunResult, quiet_progress, run

#: How much larger mu_max is in the check's solve.
FACTOR = 10.0


def capped_scene(scene: Scene, factor: float = FACTOR) -> Scene | None:
    """The scene with every law's mu_max ``factor`` times larger; None if no law has a cap."""
    materials = {"bulk": scene.bulk, "wall": scene.wall}
    if all(m is None or m.guards is None for m in materials.values()):
        return None
    changed = {
        k: m.with_guards(mu_max=m.guards.mu_max * factor) if m is not None else None
        for k, m in materials.items()
    }
    return dataclasses.replace(scene, **changed)


def check_cap(result: RunResult, comm: MPI.Comm = MPI.COMM_WORLD) -> dict:
    """Re-solve with mu_max x FACTOR and attach each qoi's change to ``result.cap_check``.

    Returns the record (also in ``summary.json``): ``factor``, ``converged``, ``qoi`` (the
    re-solve's), ``change`` (|qoi x FACTOR - qoi| per qoi; None if it did not converge or the
    laws have no cap) and ``why`` when there is no change to report.
    """
    try:
        scene, why = capped_scene(result.scene), "no viscosity cap"
    except RangeError as exc:  # a cap near the top of its range (docs/guards.md)
        scene, why = None, f"mu_max x {FACTOR:g} is out of range: {exc}"
    if scene is None:
        record = {"factor": FACTOR, "converged": None, "change": None, "why": why}
    else:
        with quiet_progress():
            other = run(scene, comm)
        ok = other.solve.converged
        record = {
            "factor": FACTOR,
            "converged": ok,
            "qoi": dict(other.qoi),
            "change": {k: abs(other.qoi[k] - v) for k, v in result.qoi.items()} if ok else None,
            **({} if ok else {"why": f"the re-solve did not converge: {other.solve.reason}"}),
        }
    result.cap_check = record
    return record
