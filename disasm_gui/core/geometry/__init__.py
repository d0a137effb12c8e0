"""Geometry (SPEC §6): item shapes as Coal collision objects, meshes read with trimesh,
union inference from the shapes, import of CAD and mesh assemblies.

Imports ``core.product`` and ``core.progress`` only (never planning or servo). The servo
reads shapes from here for the occlusion and collision checks of SPEC §7.
"""
