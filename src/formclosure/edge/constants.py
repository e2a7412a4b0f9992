"""Algorithm 2's constants, below the NumPy references (``interior_point``, ``structure_newton``,
``certificate``) and the compiled kernels, which read them through :func:`kernel_constants`:
a compiled solve imports this module and not the references."""

# the interior point (``interior_point``)
MAX_ITERATIONS = 80
TOLERANCE = 1e-12  # on the complementarity and the dual residual
KAPPA = 0.995  # fraction to the boundary
ARMIJO = 1e-4
BARRIER_TOL = 10.0  # kappa_epsilon of IPOPT's monotone barrier rule
MU_FACTOR = 0.2
MU_START = 0.1  # first barrier parameter, relative to the start's complementarity
MU_MIN = 1e-14
MAX_DAMPING = 1e8
DAMP0 = 1e-8
FIXED_WIDTH = 1e-12  # a torque range narrower than this (relative) is a fixed torque

# Newton on the identified structure's Lagrange system (``structure_newton``)
STEPS = 4

# the KKT certificate (``certificate``)
FACE_TOL = 1e-9  # relative: a face within this of the minimum is active
BOUND_TOL = 1e-10  # relative to the range: a torque this close to an extreme is at it
RESIDUAL_TOL = 1e-8  # relative to the largest active gradient


def kernel_constants() -> tuple:
    """What the compiled steps read of the references' constants: the fixed-torque width, the
    first barrier parameter, the interior point's nine constants, Newton's steps and the
    certificate's three tolerances."""
    params = (MAX_ITERATIONS, TOLERANCE, KAPPA, ARMIJO, BARRIER_TOL)
    params = tuple(float(x) for x in params + (MU_FACTOR, MU_MIN, MAX_DAMPING, DAMP0))
    tols = (float(FACE_TOL), float(BOUND_TOL), float(RESIDUAL_TOL))
    return float(FIXED_WIDTH), float(MU_START), params, int(STEPS), tols
