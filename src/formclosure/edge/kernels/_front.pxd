# Stages 1-2 of one edge set, for the search's compiled bounds (``search/kernels/_bounds.pyx``).

cdef double _sorted_angles(const double *a, double *w) noexcept nogil

cdef void _face_planes(
    const double *a, double *det_rows, double *normal_rows, double *normal_z
) noexcept nogil

cdef double q_f(double gap) noexcept nogil
