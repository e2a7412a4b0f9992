# One node or one set at a time, for the queue (``_queue.pyx``).
from libc.stdint cimport int64_t, uint64_t

cdef void _hull_level_bounds(
    const double[::1] angles, const double[:, :, ::1] points, const int64_t[:, ::1] sets,
    double level, double[::1] out,
) noexcept nogil

cdef void group_bound_one(
    const double[:, :, ::1] table, const double[:, ::1] directions,
    const double[:, :, ::1] points, const int64_t *r, const double *parent, double prune,
    double *out, double *out_dir,
) noexcept nogil

cdef Py_ssize_t expand_one(
    const int64_t *r, int64_t[:, ::1] out, Py_ssize_t n, const double[:, :, ::1] points,
    const double *u, double prune,
) noexcept nogil

cdef void _cover_masks(
    const double[:, :, ::1] table, double level, uint64_t[:, ::1] masks
) noexcept nogil

cdef bint excluded_one(
    const uint64_t[:, ::1] masks, const uint64_t[::1] full, const int64_t *r, uint64_t *buf,
    uint64_t *rest, uint64_t *need,
) noexcept nogil

