# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True
# cython: initializedcheck=False
"""``edge_optimal.edge_optimal_contacts_many`` compiled ahead of time (Cython, no GIL): the
stages of the batched Algorithm 2 for each edge set in one call.

1. force space (``_front._force_space``: Q_f of eq. 6, the case s of Prop. 2) and the distinct
   edges;
2. the face planes of eq. 5 and the closure classes (``_front._class_margins``);
3. per class holding closure: its faces (``ClassFaces.build``) and its optimum, certificate or
   cutoff (``_class_optimum.class_optimum_one``);
5. the better class, the set's certificate, gap and status.

A set whose classes are not all settled by Newton's multipliers (the reference then retries
nearby structures and may run the enumeration of step 4), or whose values are not numbers,
is marked ``deferred``: the caller solves it with the reference steps.  Everything else is
what the NumPy steps give (``tests/test_backends.py`` compares them).
"""

from libc.math cimport INFINITY
from libc.stdint cimport int8_t, int64_t

import numpy as np

from formclosure.edge.kernels._class_optimum cimport class_optimum_one
from formclosure.edge.kernels._front cimport _class_margins, _face_planes, _force_space

# status codes: ``edge_optimal._CODE`` (the driver test compares statuses with the staged steps)
cdef int8_t OPTIMAL = 1, NOT_CERTIFIED = 2, EDGES = 3, GAP = 4, BOX = 5, NONE = 6, BELOW = 7


cdef void _class_faces(
    const double *det_rows, const double *normal_rows, double sign, double *rows, double *btb
) noexcept nogil:
    """``ClassFaces.build`` of one problem: ``rows (12, 4)`` (the inward determinant rows,
    then the normals' x, y rows of each face) and ``btb (4, 16)`` = ``B_l^T B_l``."""
    cdef int f, c, i, j
    for f in range(4):
        for i in range(4):
            rows[4 * f + i] = sign * det_rows[4 * f + i]
    for f in range(4):
        for c in range(2):
            for i in range(4):
                rows[16 + 8 * f + 4 * c + i] = normal_rows[8 * f + 4 * c + i]
        for i in range(4):
            for j in range(4):
                btb[16 * f + 4 * i + j] = (
                    normal_rows[8 * f + i] * normal_rows[8 * f + j]
                    + normal_rows[8 * f + 4 + i] * normal_rows[8 * f + 4 + j]
                )


cdef int _distinct(const int64_t *e) noexcept nogil:
    """How many distinct edges hold the four contacts."""
    cdef int count = 0, m, k
    cdef bint seen
    for m in range(4):
        seen = False
        for k in range(m):
            seen = seen or e[k] == e[m]
        count += not seen
    return count


def _u8(a):
    return a.view(np.uint8)


def edge_optima(angles, lo, hi, edges, cutoff, constants):
    """Every set of ``(S, 4)`` contacts through the stages above (``cutoff (S,)``, -inf for
    none; ``constants``: the tolerances of ``edge_optimal.compiled_constants``).

    Returns a dict of ``(S, ...)`` arrays: the batch's fields, the winning class's certificate
    (``cert_*``), ``problems`` (classes solved per set) and ``deferred``."""
    cdef const double[:, ::1] a_v = angles
    cdef const double[:, ::1] lo_v = lo
    cdef const double[:, ::1] hi_v = hi
    cdef const int64_t[:, ::1] e_v = edges
    cdef const double[::1] cut_v = cutoff
    cdef Py_ssize_t n = a_v.shape[0], k
    out = {
        "quality": np.zeros(n),
        "torques": np.empty((n, 4)),
        "certified": np.zeros(n, dtype=bool),
        "upper_bound": np.empty(n),
        "status": np.zeros(n, dtype=np.int8),
        "case": np.empty(n, dtype=np.int64),
        "orientation": np.zeros(n, dtype=np.int64),
        "iterations": np.zeros(n, dtype=np.int64),
        "candidates": np.zeros(n, dtype=np.int64),
        "gap": np.zeros(n),
        "cert_certified": np.zeros(n, dtype=bool),
        "cert_residual": np.full(n, INFINITY),
        "cert_quality": np.zeros(n),
        "cert_active": np.zeros((n, 4), dtype=bool),
        "cert_at_lower": np.zeros((n, 4), dtype=bool),
        "cert_at_upper": np.zeros((n, 4), dtype=bool),
        "cert_multipliers": np.zeros((n, 4)),
        "problems": np.zeros(n, dtype=np.int8),
        "deferred": np.zeros(n, dtype=bool),
    }
    cdef double[::1] quality = out["quality"]
    cdef double[:, ::1] torques = out["torques"]
    cdef unsigned char[::1] certified = _u8(out["certified"])
    cdef double[::1] q_f = out["upper_bound"]
    cdef int8_t[::1] status = out["status"]
    cdef int64_t[::1] case = out["case"]
    cdef int64_t[::1] orientation = out["orientation"]
    cdef int64_t[::1] iterations = out["iterations"]
    cdef int64_t[::1] candidates = out["candidates"]
    cdef double[::1] gap_out = out["gap"]
    cdef unsigned char[::1] c_cert = _u8(out["cert_certified"])
    cdef double[::1] c_res = out["cert_residual"]
    cdef double[::1] c_q = out["cert_quality"]
    cdef unsigned char[:, ::1] c_act = _u8(out["cert_active"])
    cdef unsigned char[:, ::1] c_lo = _u8(out["cert_at_lower"])
    cdef unsigned char[:, ::1] c_hi = _u8(out["cert_at_upper"])
    cdef double[:, ::1] c_mult = out["cert_multipliers"]
    cdef int8_t[::1] problems = out["problems"]
    cdef unsigned char[::1] deferred = _u8(out["deferred"])
    cdef double gap_limit = constants[0], positive_tol = constants[1], gap_tol = constants[2]
    cdef double fixed_width = constants[3], mu_start = constants[4]
    cdef int steps = constants[5]
    cdef double params[9]
    cdef double tols[3]
    cdef int i
    for i in range(9):
        params[i] = constants[6 + i]
    for i in range(3):
        tols[i] = constants[15 + i]
    # one set's scratch
    cdef double gap, cut
    cdef double det_rows[16]
    cdef double normal_rows[32]
    cdef double normal_z[4]
    cdef double margin[2]
    cdef double point[8]
    cdef double rows[48]
    cdef double btb[64]
    cdef double itau[4]
    cdef double iz[4]
    cdef double ilo[4]
    cdef double ihi[4]
    cdef double it_t
    cdef unsigned char conv
    cdef int64_t iters
    # per class (problem): the reference's q_p, tau_p, bound_p, cert_p, pruned_p, ...
    cdef double q_p[2]
    cdef double tau_p[2][4]
    cdef double bound_p[2]
    cdef double res_p[2]
    cdef double mult_p[2][4]
    cdef unsigned char act_p[2][4]
    cdef unsigned char alo_p[2][4]
    cdef unsigned char ahi_p[2][4]
    cdef unsigned char bel_p[2]
    cdef unsigned char sett_p[2]
    cdef bint cert_p[2]
    cdef bint has[2]
    cdef double top, worst
    cdef bint all_certified, reached, stopped
    cdef int c, m, win, count
    with nogil:
        for k in range(n):
            for m in range(4):
                torques[k, m] = 0.5 * (lo_v[k, m] + hi_v[k, m])
            _force_space(&a_v[k, 0], &gap, &q_f[k], &case[k])
            if _distinct(&e_v[k, 0]) < 3:
                status[k] = EDGES
                continue
            if not gap < gap_limit:
                status[k] = GAP
                case[k] = 0
                continue
            _face_planes(&a_v[k, 0], det_rows, normal_rows, normal_z)
            _class_margins(det_rows, &lo_v[k, 0], &hi_v[k, 0], margin, point)
            has[0] = margin[0] > positive_tol
            has[1] = margin[1] > positive_tol
            if not (has[0] or has[1]):
                status[k] = BOX
                continue
            cut = cut_v[k]
            count = 0
            for c in range(2):
                if not has[c]:
                    continue
                count += 1
                _class_faces(det_rows, normal_rows, 1.0 if c == 0 else -1.0, rows, btb)
                class_optimum_one(
                    rows, normal_z, btb, &lo_v[k, 0], &hi_v[k, 0], &point[4 * c], cut,
                    fixed_width, mu_start, params, steps, tols, itau, &it_t, iz, ilo, ihi,
                    &conv, &iters, &bel_p[c], tau_p[c], &q_p[c], &res_p[c], act_p[c],
                    alo_p[c], ahi_p[c], mult_p[c], &sett_p[c],
                )
                iterations[k] += iters
                candidates[k] += iters + 1
                if not sett_p[c] or q_p[c] != q_p[c]:
                    deferred[k] = True
                bound_p[c] = cut if bel_p[c] else q_p[c]
                cert_p[c] = (sett_p[c] and not bel_p[c]) or bound_p[c] <= q_p[c] + gap_tol
            problems[k] = count
            if deferred[k]:
                continue
            # 5. the better class (on a tie the second, as the reference's stable sort)
            win = 1 if has[1] and (not has[0] or q_p[1] >= q_p[0]) else 0
            top = q_p[win]
            all_certified = True
            worst = -INFINITY
            reached = stopped = False
            for c in range(2):
                if has[c]:
                    all_certified = all_certified and (cert_p[c] or bound_p[c] <= top + gap_tol)
                    worst = max(worst, max(bound_p[c], q_p[c]))
                    reached = reached or (cert_p[c] and q_p[c] >= cut)
                    stopped = stopped or bel_p[c]
            gap_out[k] = max(worst - top, 0.0)
            if top > 0.0:
                quality[k] = top
                for m in range(4):
                    torques[k, m] = tau_p[win][m]
                    c_act[k, m] = act_p[win][m]
                    c_lo[k, m] = alo_p[win][m]
                    c_hi[k, m] = ahi_p[win][m]
                    c_mult[k, m] = mult_p[win][m]
                orientation[k] = 1 if win == 0 else -1
                certified[k] = all_certified
                status[k] = OPTIMAL if all_certified else NOT_CERTIFIED
                c_cert[k] = sett_p[win] and not bel_p[win]
                c_res[k] = res_p[win]
                c_q[k] = q_p[win]
            if stopped and not reached:  # a class stopped below the cutoff, none reached it
                status[k] = BELOW
                certified[k] = False
                gap_out[k] = max(cut - quality[k], 0.0)
            if not top > 0.0:
                status[k] = NONE
    return out
