"""Element type codes of the compiled element tables and the numba options of every kernel.

The codes are what :meth:`flexarm_model.elements.Element.kernel_data` (and
``mass_kernel_data``) put in :class:`flexarm_model.compiled.CompiledElements`'s ``types``.
"""


TRUSS, PLANAR_BEAM, SPATIAL_BEAM, PLANAR_HINGE, SPATIAL_HINGE, EULER_NORM = 0, 1, 2, 3, 4, 5
POINT_MASS, NODE_INERTIA, BEAM_MASS = 10, 11, 12
# drive inertia (elements.DriveInertia): mass coordinates = the deformations of element type t
DRIVE_BASE = 20

_opts = dict(cache=True, nogil=True, fastmath=False)
