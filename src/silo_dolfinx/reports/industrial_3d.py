"""An industrial 3D silo on paper: unknowns, time and ranks with MUMPS ([3d] item 4).

No run: the projection combines three measured records. The plane silo's mesh-family study
(docs/accuracy/grading.csv) gives the error of the graded cell-mean solution at refinement r;
the 3D silo is assumed to need the same resolution of its radial-vertical section, swept over a
quarter (centric outlet, two symmetry planes) or a half (eccentric outlet, one plane) of the
circle with cells as wide as they are deep. The 3D bench (docs/bench/bench_3d.csv) gives the
unknowns per hexahedron and MUMPS' numeric factorisation time and memory against the unknowns,
fitted as powers at 1 and 2 ranks; beyond 2 ranks every doubling of the ranks is assumed to
speed the factorisation up as the measured doubling from 1 to 2 did (optimistic: MUMPS' parallel
efficiency falls with the ranks). The steps per solve are the plane silo's (docs/bench/bench.md:
10 grid-sequenced, 30 from scratch at 1.06M unknowns).

The same projection with the solver the 3D scenes use (:func:`project_low_rank`: block low-rank
factors kept over the Newton steps, Q2 x P1disc) fits the time of a Newton step on the run's
mesh and the peak memory of whole sequenced runs (docs/bench/reuse_3d.csv, 2 ranks) and takes
the 1 -> 2 rank speed-up of a Newton step from runs on one and two ranks back to back
(docs/bench/reuse_3d_ranks.csv). Units: m, s, GB.
"""

from __future__ import annotations

import math

from ..meshes import SiloGeometry
from ..tables import markdown_table
from . import grading
from .bench_3d import lu_fits
from .rates import fit_exponent

#: Newton steps of the fine mesh: grid-sequenced and from scratch (plane silo, 1.06M unknowns).
STEPS = (10, 30)
#: Memory a rank may use, GB (a 128 GB node of 32 cores).
GB_PER_RANK = 4.0
#: The domains: name and share of the full circle.
DOMAINS = (("quarter (centric)", 0.25), ("half (eccentric)", 0.5))
#: The 3D scenes' solver in docs/bench/reuse_3d.csv, and the runs its fits start from.
LOW_RANK = "kept_blr"
LOW_RANK_FROM_DOFS = 1e5
#: Pressure unknowns per hexahedron: DQ1 (the LU bench's pair) and P1disc (the 3D default).
DQ1_PER_HEX, P1DISC_PER_HEX = 8, 4


def section_counts(refinement: int, height_ratio: float) -> tuple[int, int]:
    """(cells across the radius, cells up the height) of the plane silo's section at r.

    The rows scale with the silo's height over its diameter against the paper silo's.
    """
    g = SiloGeometry()
    across = (g.n_across + g.layer_rows) * refinement
    paper_ratio = (g.bin_height + g.hopper_height) / g.bin_width
    rows = (g.n_hopper + g.n_bin) * refinement * height_ratio / paper_ratio
    return across, round(rows)


def _on_ranks(gb: float, seconds_2_ranks: float, speedup: float, gb_per_rank: float):
    """(ranks, seconds): the ranks that hold ``gb`` and the time on them.

    The ranks are the power of 2 (>= 2) that holds ``gb`` at ``gb_per_rank`` a rank; each
    doubling from 2 ranks gains ``speedup``.
    """
    ranks = max(2, 2 ** math.ceil(math.log2(gb / gb_per_rank)))
    return ranks, seconds_2_ranks / speedup ** math.log2(ranks / 2)


def project(
    rows_3d: list[dict],
    grading_rows: list[dict],
    diameter: float = 10.0,
    height: float = 30.0,
    levels: tuple[int, ...] = (4, 8, 16),
    gb_per_rank: float = GB_PER_RANK,
) -> tuple[list[dict], dict]:
    """Per resolution and domain: unknowns, LU time and memory, ranks, solve time.

    Returns the rows and the basis (unknowns per cell, exponents, 1 -> 2 rank speed-up, and
    the silo and rank size asked for).
    """
    ok = [r for r in rows_3d if r.get("converged")]
    fits = {f["ranks"]: f for f in lu_fits(ok)}
    two = fits[2]
    last = two["last"]
    n0, t0 = last["ndofs"], last["numeric_s_per_factorisation"]
    same = next(r for r in ok if r["ranks"] == 1 and r["ndofs"] == n0)
    basis = dict(
        per_cell=n0 / last["cells_per_side"] ** 3,
        n0=n0,
        t0=t0,
        mb0=last["total_mb"] - two["base_mb"],
        k_lu=two["k_lu"],
        k_lu_1=fits[1]["k_lu"],
        k_mem=two["k_mem"],
        speedup=same["numeric_s_per_factorisation"] / t0,  # one doubling of the ranks
        diameter=diameter,
        height=height,
        gb_per_rank=gb_per_rank,
    )
    silo = [r for r in grading_rows if r["case"] == "silo"]
    refs = grading.references(silo)
    graded = {r["refinement"]: r for r in silo if r["family"] == "graded" and r.get("converged")}
    out = []
    for level in levels:
        if level not in graded:
            continue
        err = {
            k: 100.0 * (graded[level][k] / refs[k][0] - 1.0)
            for k in ("discharge", "max_wall_stress_kPa")
        }
        across, up = section_counts(level, height / diameter)
        for name, share in DOMAINS:
            cells = share * math.pi * across**2 * up  # a disc of `across` cells of radius
            n = cells * basis["per_cell"]
            t2 = t0 * (n / n0) ** basis["k_lu"]
            gb = (two["base_mb"] + basis["mb0"] * (n / n0) ** basis["k_mem"]) / 1e3
            ranks, t_p = _on_ranks(gb, t2, basis["speedup"], gb_per_rank)
            out.append(
                dict(
                    level=level,
                    discharge_error=err["discharge"],
                    peak_error=err["max_wall_stress_kPa"],
                    domain=name,
                    cells=cells,
                    unknowns=n,
                    seconds_2_ranks=t2,
                    gb=gb,
                    ranks=ranks,
                    seconds=t_p,
                )
            )
    return out, basis


def _fine_step_s(row: dict) -> float:
    """Seconds of one Newton step on the run's mesh (its companions aside)."""
    return (row["total_s"] - row["companion_s"]) / row["steps"]


def project_low_rank(
    reuse_rows: list[dict],
    rank_pairs: list[dict],
    sections: list[dict],
    per_cell_dq1: float,
    gb_per_rank: float = GB_PER_RANK,
) -> tuple[list[dict], dict]:
    """The rows of :func:`project` (``sections``) with the 3D scenes' solver, and its basis.

    Fitted over the converged 2-rank ``LOW_RANK`` runs from ``LOW_RANK_FROM_DOFS`` unknowns:
    a Newton step on the run's mesh ~ N^k_step and the total peak memory (twice the largest
    rank) ~ N^k_mem; the speed-up of a Newton step from 1 to 2 ranks at the largest level of
    ``rank_pairs`` run on both (back to back), assumed for every further doubling. The unknowns
    are the LU rows' with the P1disc pressure (``per_cell_dq1`` less the pressure difference
    per hexahedron).
    """

    def runs(rows, ranks):
        return [
            r
            for r in rows
            if r.get("variant") == LOW_RANK and r.get("converged") and r.get("ranks") == ranks
        ]

    two = sorted(
        (r for r in runs(reuse_rows, 2) if r["ndofs"] >= LOW_RANK_FROM_DOFS),
        key=lambda r: r["ndofs"],
    )
    ones = {r["level"]: r for r in runs(rank_pairs, 1)}
    both = [r for r in runs(rank_pairs, 2) if r["level"] in ones]
    if len(two) < 2 or not both:
        raise ValueError(
            f"the low-rank projection needs two converged 2-rank '{LOW_RANK}' runs from "
            f"{LOW_RANK_FROM_DOFS:g} unknowns, and one level run on 1 and on 2 ranks"
        )
    dofs = [r["ndofs"] for r in two]
    last = two[-1]
    pair = max(both, key=lambda r: r["ndofs"])
    basis = dict(
        per_cell=per_cell_dq1 - DQ1_PER_HEX + P1DISC_PER_HEX,
        n0=last["ndofs"],
        t0=_fine_step_s(last),
        gb0=2 * last["peak_mb"] / 1e3,
        k_step=fit_exponent(dofs, [_fine_step_s(r) for r in two]),
        k_mem=fit_exponent(dofs, [r["peak_mb"] for r in two]),
        speedup=_fine_step_s(ones[pair["level"]]) / _fine_step_s(pair),
        speedup_ndofs=pair["ndofs"],
        fits_from=dofs[0],
        steps=(min(r["steps"] for r in two), max(r["steps"] for r in two)),
        gb_per_rank=gb_per_rank,
    )
    out = []
    for sec in sections:
        n = sec["cells"] * basis["per_cell"]
        grow = n / basis["n0"]
        t2 = basis["t0"] * grow ** basis["k_step"]
        gb = basis["gb0"] * grow ** basis["k_mem"]
        ranks, seconds = _on_ranks(gb, t2, basis["speedup"], gb_per_rank)
        out.append(dict(sec, unknowns=n, seconds_2_ranks=t2, gb=gb, ranks=ranks, seconds=seconds))
    return out, basis


def _low_rank_section(rows: list[dict], b: dict, lu_rows: list[dict]) -> list[str]:
    """Markdown of :func:`project_low_rank`: its basis, table and what limits it."""
    fewest, most = b["steps"]
    table = [
        [
            r["level"],
            r["domain"],
            f"{r['unknowns'] / 1e6:.1f}M",
            f"{r['seconds_2_ranks'] / 3600:.3g}",
            f"{r['gb']:,.0f}",
            f"{r['ranks']:,}",
            f"{r['seconds']:,.0f}",
            " – ".join(f"{k * r['seconds'] / 3600:.2g}" for k in (fewest, most)),
        ]
        for r in rows
    ]
    head = ["2D level r", "domain", "unknowns", "h per Newton step, 2 ranks", "GB"]
    head += [f"ranks at {b['gb_per_rank']:g} GB", "s per Newton step there"]
    head += [f"h per solve ({fewest} – {most} steps)"]
    quarter = [r for r in rows if r["domain"] == DOMAINS[0][0]]
    coarsest = min(quarter, key=lambda r: r["level"]) if quarter else None
    text = [
        "## With the 3D scenes' solver: block low-rank factors kept over the Newton steps",
        "",
        f"The same sections with Q2 x P1disc ({b['per_cell']:.1f} unknowns per hexahedron) and "
        f"the solver the 3D scenes use (`--factorisation low-rank`, kept under GMRES; "
        f"[reuse_3d.md](reuse_3d.md)). Fitted over its sequenced 2-rank runs from "
        f"{b['fits_from']} to {b['n0']} unknowns: a Newton step on the run's mesh "
        f"~ N^{b['k_step']:.2f} ({b['t0']:.0f} s at {b['n0']}) and the peak memory of the run "
        f"~ N^{b['k_mem']:.2f} ({b['gb0']:.1f} GB over 2 ranks there); 1 -> 2 ranks sped a Newton "
        f"step up {b['speedup']:.2f}x at {b['speedup_ndofs']} unknowns, assumed for every further "
        f"doubling; {fewest}–{most} Newton steps on the run's mesh, as measured (companions "
        "aside). The exponents come from a factor of "
        f"{b['n0'] / b['fits_from']:.1f} in the unknowns and are applied far beyond it.",
        "",
        *markdown_table(head, table),
        "",
    ]
    if coarsest:
        kb = b["gb0"] * 1e6 / b["n0"]
        shares = [r["gb"] / lu["gb"] for r, lu in zip(rows, lu_rows, strict=True)]
        text += [
            "Against exact LU (the table above, Q2 x DQ1) the low-rank runs take "
            f"{min(shares):.2f}–{max(shares):.2f} of the memory, and theirs grows nearly as N "
            f"(N^{b['k_mem']:.2f}). "
            f"What limits them is the memory per unknown, {kb:.0f} kB at {b['n0']} unknowns: the "
            f"coarsest centric quarter here (level {coarsest['level']}, discharge "
            f"{coarsest['discharge_error']:+.1f} %) needs {coarsest['gb']:,.0f} GB, "
            f"{coarsest['ranks']:,} ranks at {b['gb_per_rank']:g} GB. The times assume the "
            "measured 1 -> 2 rank speed-up for every doubling, which MUMPS does not keep to "
            "thousands of ranks.",
            "",
        ]
    return text


def projection(
    rows_3d: list[dict],
    grading_rows: list[dict],
    reuse_rows: list[dict] | None = None,
    rank_pairs: list[dict] | None = None,
    **kwargs,
) -> str:
    """Markdown of :func:`project` (same arguments): the table and what limits it.

    With ``reuse_rows`` and ``rank_pairs`` (docs/bench/reuse_3d.csv, reuse_3d_ranks.csv) also
    the projection with the 3D scenes' solver (:func:`project_low_rank`).
    """
    rows, b = project(rows_3d, grading_rows, **kwargs)
    low_rank = []
    if reuse_rows is not None and rank_pairs is not None:
        lr_rows, lr = project_low_rank(
            reuse_rows, rank_pairs, rows, b["per_cell"], b["gb_per_rank"]
        )
        low_rank = _low_rank_section(lr_rows, lr, rows)
    diameter, height, gb_per_rank = b["diameter"], b["height"], b["gb_per_rank"]
    table = [
        [
            r["level"],
            f"{r['discharge_error']:+.1f} / {r['peak_error']:+.1f}",
            r["domain"],
            f"{r['cells'] / 1e6:.2f}M",
            f"{r['unknowns'] / 1e6:.1f}M",
            f"{r['seconds_2_ranks'] / 3600:.3g}",
            f"{r['gb']:,.0f}",
            f"{r['ranks']:,}",
            f"{r['seconds']:,.0f}",
            " – ".join(f"{s * r['seconds'] / 3600:.2g}" for s in STEPS),
        ]
        for r in rows
    ]
    head = ["2D level r", "2D error: discharge / peak, %", "domain", "hexahedra", "unknowns"]
    head += ["h per factorisation, 2 ranks", "GB (LU)", f"ranks at {gb_per_rank:g} GB"]
    head += ["s per factorisation there", "h per solve (10 – 30 steps)"]
    quarter = [r for r in rows if r["domain"] == DOMAINS[0][0]]
    finest = max(quarter, key=lambda r: r["level"]) if quarter else None
    grow = (
        f"unknowns by 8, the memory by {8 ** b['k_mem']:.0f} and the time by {8 ** b['k_lu']:.0f}"
    )
    limits = (
        f"- Exact LU's fill. Memory grows as N^{b['k_mem']:.2f} (nested dissection: "
        f"N^(4/3)) and work as N^{b['k_lu']:.2f} (N^2 asymptotically), so every halving of the "
        f"cell size multiplies the {grow}."
    )
    if finest:
        limits += (
            f" The centric quarter at the plane silo's finest level here ({finest['level']}, "
            f"discharge {finest['discharge_error']:+.1f} %) needs {finest['gb'] / 1e3:,.0f} TB and "
            f"{finest['ranks']:,} ranks, far past MUMPS' useful parallel range (its efficiency "
            "falls with the ranks, which this table does not include)."
        )
    return "\n".join(
        [
            f"# A {diameter:g} m by {height:g} m silo in 3D with MUMPS, on paper "
            "(`scripts/industrial_3d.py`)",
            "",
            "[3d] (#25) item 4. Not a run: the plane silo's mesh study gives the error of each "
            "section resolution (graded, cell viscosity, against its extrapolated references), "
            "the 3D bench the unknowns per hexahedron and what MUMPS LU costs "
            f"(`silo_dolfinx.reports.industrial_3d`). {b['per_cell']:.1f} unknowns per Q2 x DQ1 "
            f"hexahedron; numeric factorisation ~ N^{b['k_lu']:.2f} (2 ranks; "
            f"N^{b['k_lu_1']:.2f} on 1) and memory ~ N^{b['k_mem']:.2f} from {b['n0']} unknowns "
            f"({b['t0']:.1f} s, {b['mb0'] / 1e3:.1f} GB); 1 -> 2 ranks sped the factorisation up "
            f"{b['speedup']:.2f}x, assumed for every further doubling (optimistic). The section "
            f"is the plane silo's, its rows scaled to H/D = {height / diameter:g}, swept over "
            "the domain with cells as wide as deep, its wall layer as in the plane silo (2 % of "
            f"the diameter: {0.02 * diameter:g} m). Ranks: the power of 2 that holds the LU "
            f"memory at {gb_per_rank:g} GB a rank.",
            "",
            *markdown_table(head, table),
            "",
            *low_rank,
            "## What limits it",
            "",
            limits,
            "- What would remove it: a solver whose cost and memory grow as N (a Krylov method "
            "with a multigrid or augmented-Lagrangian block preconditioner, [3d] item 3). The "
            "one measured ([krylov.md](krylov.md), its memory section: the velocity solved by CG "
            "with GAMG inside the Schur split) keeps its memory near N, but a solve takes tens "
            "of times as long as an LU one; one multigrid cycle per outer iteration instead does "
            "not converge in a bounded count on this element pair (docs/solver_research.md).",
            "- The step counts assume the 3D solve converges as the plane one does; a 3D "
            "eccentric flow channel is not measured.",
            "",
        ]
    )
