"""Element type codes of the compiled element tables, and the decorator of every kernel.

The codes are what :meth:`flexarm_model.elements.Element.kernel_data` (and
``mass_kernel_data``) put in :class:`flexarm_model.compiled.CompiledElements`'s ``types``.

:func:`kernel` is ``numba.njit(**_opts)`` with one difference: a call from compiled code
is compiled for the plain types of its arguments, never for their literal values. numba
otherwise compiles a separate specialization for every combination of constant integers
or booleans a caller passes (the jet helpers were compiled 65 times for 10 functions, the
element evaluations twice for ``full`` True and False); LLVM inlines the small helpers and
folds the constants all the same, so only the compile time changes.

``@kernel(inline=True)`` inlines a kernel into its callers in numba's IR instead. numba
compiles every kernel to a library of its own that holds an optimised copy of its whole
callee tree (LLVM optimises and emits machine code for each copy): a helper of an
integrator that calls :func:`.plant.plant_rhs` would add a copy of KIN and eq. 13 (about
3 s of the cold compile). IR inlining re-types and re-lowers the helper at every call
site, so it pays only for such helpers with few call sites; small formulas called from
many places stay ordinary kernels (LLVM inlines or calls them). The generated element
passes (:mod:`.element_kernels`) are ordinary kernels, one per element type and pass; only
their type-code dispatchers are IR-inlined.

:func:`specialize` compiles one kernel's source again with some of the kernels it calls
swapped: how each integrator is written once for both plant structures, the dense one and
the banded one (:mod:`.radau5`, :mod:`.trbdf2`).
"""
from types import FunctionType

from numba import njit
from numba.core import types


TRUSS, PLANAR_BEAM, SPATIAL_BEAM, PLANAR_HINGE, SPATIAL_HINGE, EULER_NORM = 0, 1, 2, 3, 4, 5
POINT_MASS, NODE_INERTIA, BEAM_MASS, BEAM_MASS_ROTARY = 10, 11, 12, 13  # beam: without, with rotary inertia
# drive inertia (elements.DriveInertia): mass coordinates = the deformations of element type t
DRIVE_BASE = 20

_opts = dict(cache=True, nogil=True, fastmath=False)


def kernel(fn=None, *, inline=False):
    """``njit(**_opts)(fn)``, typed for plain (not literal) argument types when called from
    compiled code; omitted defaults stay as they are. ``@kernel(inline=True)``: inlined
    into its callers in numba's IR, no compiled function of its own."""
    if fn is None:
        return lambda f: kernel(f, inline=inline)
    disp = njit(**(dict(_opts, inline="always") if inline else _opts))(fn)
    resolve = disp.get_call_template

    def get_call_template(args, kws):
        return resolve(tuple(types.unliteral(a) for a in args),
                       {k: types.unliteral(v) for k, v in kws.items()})

    disp.get_call_template = get_call_template
    return disp


def _bound(template, name, hooks):
    """A copy of the Python function of the kernel ``template``, named ``name``, whose
    globals named in ``hooks`` are bound to the given objects (see :func:`specialize`)."""
    py = template.py_func
    unused = sorted(k for k in hooks if k not in py.__code__.co_names)
    if unused:
        raise ValueError(f"specialize({py.__name__!r} as {name!r}): the template does not "
                         f"use the name(s) {', '.join(unused)}")
    scope = dict(py.__globals__)
    scope.update(hooks)
    fn = FunctionType(py.__code__, scope, name, py.__defaults__, py.__closure__)
    fn.__qualname__ = name
    return fn


def specialize(template, name, doc=None, **hooks):
    """The kernel ``name``: the source of the kernel ``template`` compiled with the globals
    named in ``hooks`` bound to other kernels (or constants) instead of its module's.

    numba resolves a global function at compile time, as a constant: each specialization
    calls its own hooks directly, LLVM inlines them as in the template, and there is no
    dispatch at run time. This is how an integrator is written once for several plant
    structures: :func:`.radau5.radau5_plant` is RADAU5 of the dense plant, and
    ``specialize(radau5_plant, "radau5_banded", plant_rhs=banded_plant_rhs, ...)`` the
    same step control on the banded one. The template's own globals are copied when this
    is called (define it after everything the template uses). numba keys a function's
    cache file on its file, qualified name and first line, so the specialization
    (qualified name ``name``) has its own cache entries.

    Raises ValueError when the template's code does not use a hook's name (a typo would
    otherwise leave the template's kernel in place, silently).
    """
    fn = _bound(template, name, hooks)
    fn.__doc__ = doc if doc is not None else template.py_func.__doc__
    return kernel(fn, inline=template.targetoptions.get("inline") == "always")


def python_twin(template, name, **hooks):
    """The source of the kernel ``template`` as a plain Python function (not compiled) with
    the globals named in ``hooks`` bound to Python objects: the same step of an integrator
    for a right-hand side that compiled code cannot call (a Python function), as
    :class:`flexarm_model.integrators.TRBDF2` runs :func:`.trbdf2.plant_trbdf2`. The
    kernels the template calls and that are not hooks run compiled, called from Python.
    ValueError as :func:`specialize`."""
    fn = _bound(template, name, hooks)
    fn.__doc__ = template.py_func.__doc__
    return fn
