"""A profile turned upright and extruded along y into hexahedra (the slab, the rectangular silo).

The profile of :mod:`.profile` lies in the plane (x, y); it is rotated so that its y becomes
the vertical z, then extruded along +y in stages, each from the end faces of the one before.
"""

from __future__ import annotations

import math

from mpi4py import MPI

import gmsh

from .groups import GmshSession, TaggedMesh, facets_by_position, from_gmsh_model, set_order
from .profile import Profile, profile_geometry


def extrude_profile(
    p: Profile, comm: MPI.Comm, stages: list[tuple], mirrored: bool = False
) -> TaggedMesh:
    """Mesh the extruded profile with gmsh on rank 0 and distribute it (cell groups only).

    Args:
        p: the profile.
        comm: the communicator.
        stages: (length along y in m, element layers, cumulative layer heights in (0, 1] or
            None for uniform ones, cell group or None for each block's own: ``bulk`` or
            ``wall_layer``), extruded one after the other.
        mirrored: the profile and its mirror image about x = 0 (the full width), joined on
            x = 0 into one conforming mesh.
    """
    with GmshSession(comm) as active:
        if active:
            blocks, _ = profile_geometry(p)
            geo, model = gmsh.model.geo, gmsh.model
            if mirrored:
                image, _ = profile_geometry(p, mirror=True)
                blocks = {name: blocks[name] + image[name] for name in blocks}
                geo.removeAllDuplicates()  # the points and lines on x = 0, once
            surfaces = [(2, s) for tags in blocks.values() for s in tags]
            geo.rotate(surfaces, 0, 0, 0, 1, 0, 0, math.pi / 2)  # (x, y, 0) -> (x, 0, y)
            volumes: dict[str, list[int]] = {name: [] for name in blocks}
            for name, tags in blocks.items():
                for s in tags:
                    face = [(2, s)]
                    for length, layers, heights, group in stages:
                        counts = [1] * layers if heights else [layers]
                        out = geo.extrude(face, 0, length, 0, counts, heights or [], True)
                        volumes[group or name] += [tag for dim, tag in out if dim == 3]
                        face = [(dim, tag) for dim, tag in out if dim == 2][:1]  # its end
            geo.synchronize()
            for name, tags in volumes.items():
                model.setPhysicalName(3, model.addPhysicalGroup(3, tags), name)
            model.mesh.generate(3)
            set_order(p.order)
        return from_gmsh_model(comm, gdim=3)


def name_faces(tagged: TaggedMesh, names: tuple[str, ...], rules) -> TaggedMesh:
    """The mesh with its boundary faces named by position (:func:`facets_by_position`)."""
    mesh = tagged.mesh
    facet_tags, facet_groups = facets_by_position(mesh, names, rules)
    groups = {n: g for n, g in tagged.groups.items() if g[0] == mesh.topology.dim}
    return TaggedMesh(mesh, tagged.cell_tags, facet_tags, {**groups, **facet_groups})
