from libc.stdint cimport int64_t

# The interior point and Newton's polish of one problem, for ``_class_optimum.pyx``.
# rows: (12, 4) row-major (4 determinant rows, then the normals' x and y rows of each face),
# nz: (4,), btb: (4, 16), vectors of 4, x: (9,).

cdef void faces_at(
    const double *rows, const double *nz, const double *tau,
    double *d, double *grad, double *v, double *inv,
) noexcept nogil

cdef void min_distance_minus(
    const double *rows, const double *nz, const double *tau, double t, double *out
) noexcept nogil

cdef void solve_one(
    const double *rows, const double *nz, const double *btb, const double *lo, const double *hi,
    const unsigned char *free, double *tau, double *t, double *z, double *nu_lo, double *nu_hi,
    double *mu, unsigned char *converged, int64_t *iterations, const double *params,
    double cutoff, unsigned char *below,
) noexcept nogil

cdef void newton_one(
    const double *rows, const double *nz, const double *btb, double *x,
    const unsigned char *active, const unsigned char *fixed, const double *bound, int steps,
) noexcept nogil
