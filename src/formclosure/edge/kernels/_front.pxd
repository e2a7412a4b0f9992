from libc.stdint cimport int64_t

# Stages 1-2 of one edge set, for the search's compiled bounds (``search/kernels/_bounds.pyx``).

cdef double _sorted_angles(const double *a, double *w) noexcept nogil

cdef void _face_planes(
    const double *a, double *det_rows, double *normal_rows, double *normal_z
) noexcept nogil

cdef double q_f(double gap) noexcept nogil

cdef void _force_space(const double *a, double *gap, double *q_f, int64_t *case) noexcept nogil

cdef void _class_margins(
    const double *rows, const double *lo, const double *hi, double *margin, double *point
) noexcept nogil
