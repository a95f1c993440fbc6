"""silo_dolfinx: steady mass-flow discharge of granular solids in silos and hoppers.

The viscoplastic penalty model of Elaskar, Godoy, Gray and Stiles (2000) in FEniCSx. Units
throughout: m, kPa, s (viscosity in kPa s, fluidity in 1/(kPa s), rho g in kPa/m).
"""

# The dolfinx binary wheel must load mpi4py.MPI before any compiled binding; a conda or distro
# dolfinx only needs mpi4py first. Done once here so no other module has to care.
try:
    import dolfinx_solver  # noqa: F401
except ImportError:  # pragma: no cover - dolfinx from conda-forge or a distribution
    from mpi4py import MPI  # noqa: F401

__version__ = "0.1.0"
