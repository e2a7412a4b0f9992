from libc.stdint cimport int64_t

# One problem (edge set, orientation class) through ``class_optima``'s compiled steps, for
# ``_edge_optimal.pyx``.  rows (12, 4), nz (4,), btb (4, 16) as in ``_interior_point.pxd``;
# params: the interior point's nine constants, tols: the certificate's three.

cdef void class_optimum_one(
    const double *rows, const double *nz, const double *btb, const double *lo, const double *hi,
    const double *point, double cut, double fixed_width, double mu_start, const double *params,
    int steps, const double *tols, double *itau, double *it_t, double *iz, double *ilo,
    double *ihi, unsigned char *conv, int64_t *iters, unsigned char *bel, double *tau,
    double *qual, double *resid, unsigned char *active, unsigned char *alo, unsigned char *ahi,
    double *mult, unsigned char *settled,
) noexcept nogil
