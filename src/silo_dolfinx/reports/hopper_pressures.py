"""Wall pressures against EN 1991-4: the paper's two cases and one designer case.

Each case is solved with its error bar (:func:`silo_dolfinx.companions.run_with_error_bar`)
and drawn with the EN 1991-4 curves of :func:`silo_dolfinx.standards.reference_curves`: Janssen
in a bin, the slice solution in the hopper for filling and discharge (one curve in a shallow
hopper), a steep hopper's discharge curve starting from the switch peak F_e p_vft at a
bin-hopper transition. Units: m, kPa.
"""

from __future__ import annotations

import itertools
from pathlib import Path

from mpi4py import MPI

import numpy as np

from ..cases import case_scene
from ..companions import run_with_error_bar
from ..io import wall_figure
from ..standards import HOPPER_DISCHARGE, SHALLOW_HOPPER, reference_curves
from ..tables import markdown_table

#: The paper's wall layer and the Coulomb wall of [walls], each case with both.
WALLS = ("layer", "coulomb")

#: name -> (case, overrides): the paper's silo and hopper, and a designer's steel silo (a
#: cylindrical bin over a 25 deg cone, phi = 30 deg, phi_w = 20 deg, rho = 1500 kg/m^3).
CASES = {
    "paper silo": ("silo", {}),
    "paper hopper": ("hopper", {}),
    "designer silo": (
        "hopper",
        dict(
            bin_height=3.0,
            cone_height=2.0,
            half_angle_deg=25.0,
            outlet_radius=0.15,
            phi=30.0,
            phi_wall=20.0,
            rho=1500.0,
        ),
    ),
}


def run_cases(out: Path, refinement: int = 4, comm: MPI.Comm = MPI.COMM_WORLD) -> list[dict]:
    """Solve every case, write its figure into ``out``; one row per case (rank 0 writes)."""
    rows = []
    for (name, (case, params)), wall in itertools.product(CASES.items(), WALLS):
        scene = case_scene(case, refinement=refinement, wall_friction=wall, **params)
        r = run_with_error_bar(scene, comm)
        refs, note = reference_curves(scene)
        q, e = r.qoi, r.qoi_error or {}
        png = f"{name.replace(' ', '_')}_{wall}.png"
        if comm.rank == 0:
            wall_figure(r, out / png, f"{name}, {wall} wall: ")
        en = {label: (y, kpa) for label, y, kpa in refs}
        discharge = [v for k, v in en.items() if "discharge" in k]
        en_peak = max(float(np.max(kpa)) for _, kpa in discharge) if discharge else np.nan
        hopper = en.get(HOPPER_DISCHARGE) or en.get(SHALLOW_HOPPER)
        rows.append(
            dict(
                case=name,
                wall=wall,
                friction={k: v["wall_friction"] if v else None for k, v in r.wall_ratios.items()},
                png=png,
                converged=r.solve.converged,
                peak=q["max_wall_stress_kPa"],
                peak_error=e.get("max_wall_stress_kPa", np.nan),
                height=q["max_wall_stress_height_m"],
                en_discharge_peak=en_peak,
                en_switch=float(hopper[1][-1]) if hopper is not None else np.nan,
                note=note,
            )
        )
        del r
    return rows


def report(rows: list[dict], refinement: int) -> str:
    """Markdown: the computed peak with its error bar against EN 1991-4, then the figures."""
    lines = [
        "# Wall pressures against EN 1991-4",
        "",
        f"Refinement {refinement}, default law and mesh, converged to 1e-8, with the error bar"
        " of the companion mesh (`scripts/hopper_pressures.py`), each case with the paper's "
        "wall layer and with the Coulomb wall (`--wall-friction coulomb`, tau = tan(phi_w) "
        "sigma_n where the wall slides; docs/design/wall_friction.md). EN 1991-4 curves: "
        "Janssen in the bin (filling, and discharge x 1.15) and the slice solution p_n = F "
        "p_v in the hopper. A steep hopper (eq. 6.1, tan beta < (1 - K) / (2 mu_h)) gets "
        "filling, F_f = 1 - 0.2 / (1 + tan beta / mu_h), and discharge, F_e, the discharge "
        "curve starting at the transition from the switch value F_e p_vft. A shallow one "
        "mobilises only mu_heff = (1 - K) / (2 tan beta) (6.26), with F_f, and its discharge "
        "loads are its filling loads: one curve. The exponent n of p_v is the slice balance S"
        " [F (1 + mu cot beta) - 1]: for a cone the S (F mu cot beta + F) - 2 of Sec. 6.3, "
        "with F_f eq. (6.28); in a wedge the -2 form would put 1.9 to 5.8 times the weight on"
        " the walls (tested). I could not consult the standard's text here: (6.1) and (6.28) "
        "are as Dlubal's worked example states them (knowledge-base article 001450); (6.26), "
        "F_f, F_e and the shallow discharge rule agree with two public implementations "
        "(sthanhe/engMan `Silo.m`, keipalahniuk/silo-calcs); all forms are those stated in "
        "`silo_dolfinx.standards`.",
        "",
    ]
    body = [
        [
            r["case"],
            r["wall"],
            " / ".join(f"{v:.2f}" if v is not None else "-" for v in r["friction"].values()),
            f"{r['peak']:.3f} +- {r['peak_error']:.2g}",
            f"{r['height']:.2f}",
            f"{r['en_discharge_peak']:.3f}",
            f"{r['en_switch']:.3f}" if np.isfinite(r["en_switch"]) else "-",
            f"{100 * (r['peak'] - r['en_discharge_peak']) / r['en_discharge_peak']:+.0f} %",
        ]
        for r in rows
    ]
    lines += markdown_table(
        [
            "case",
            "wall",
            "mobilised tau/sigma_n bin / hopper",
            "model peak sigma_n kPa",
            "at m",
            "EN discharge peak kPa",
            "EN hopper value at the transition kPa",
            "model - EN",
        ],
        body,
    )
    for r in rows:
        title = f"{r['case']}, {r['wall']} wall"
        lines += ["", f"## {title}", "", r["note"], "", f"![{title}]({r['png']})"]
    return "\n".join(lines) + "\n"
