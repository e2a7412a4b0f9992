"""The compiled interior-point kernel against the NumPy reference, and the proven class bound."""

from __future__ import annotations

import numpy as np
import pytest

from formclosure.base.backend import backend_in_use
from formclosure.crosscheck import _solver
from formclosure.edge import class_optimum, edge_optimal
from formclosure.edge.certificate import certify_many, class_upper_bound
from formclosure.edge.class_optimum import class_optima
from formclosure.edge.closure_region import class_margins
from formclosure.edge.edge_optimal import edge_optimal_contacts_many
from formclosure.edge.interior_point import interior_point, interior_start
from formclosure.edge.kernels import _front
from formclosure.edge.structure_newton import identify, polish
from formclosure.geometry.samples import random_edge_sets
from formclosure.model.face_affine import ClassFaces, face_planes
from formclosure.model.force_space import bounds_and_case, upper_bounds

SETS = random_edge_sets(400, seed=13)
ANGLES = np.array([s[1] for s in SETS])
LO = np.array([s[2] for s in SETS])
HI = np.array([s[3] for s in SETS])


def problems():
    gap, _ = upper_bounds(ANGLES)
    ok = np.flatnonzero(gap < np.pi - 1e-12)
    margin, point = class_margins(ANGLES[ok], LO[ok], HI[ok])
    rows, cls = np.nonzero(margin > 1e-12)
    sets = ok[rows]
    sign = np.where(cls == 0, 1.0, -1.0)
    faces = ClassFaces.build(face_planes(ANGLES[sets]), sign)
    start = interior_start(faces, LO[sets], HI[sets], point[rows, cls])
    return sets, sign, faces, start


def test_make_install_provides_the_compiled_backend():
    assert backend_in_use("auto") == "compiled"
    assert backend_in_use("numpy") == "numpy"
    with pytest.raises(ValueError, match="backend must be one of"):
        backend_in_use("fortran")


def test_compiled_iterates_follow_the_numpy_reference():
    sets, _, faces, start = problems()
    lo, hi = LO[sets], HI[sets]
    ref = interior_point(faces, lo, hi, start, backend="numpy")
    fast = interior_point(faces, lo, hi, start, backend="compiled")
    # same algorithm: the same values to rounding, mostly in the same number of iterations
    assert np.abs(ref.t - fast.t).max() < 1e-8
    assert np.mean(ref.iterations == fast.iterations) > 0.6
    assert np.mean(ref.converged == fast.converged) > 0.95


def test_compiled_polish_follows_the_numpy_reference():
    sets, _, faces, start = problems()
    lo, hi = LO[sets], HI[sets]
    ipm = interior_point(faces, lo, hi, start, backend="numpy")
    structure = identify(faces, lo, hi, ipm)
    mu = ipm.face_multipliers / ipm.face_multipliers.sum(axis=1, keepdims=True)
    args = (faces, lo, hi, ipm.tau, mu, ipm.t, structure)
    tau_ref, mu_ref = polish(*args, backend="numpy")
    tau_fast, mu_fast = polish(*args, backend="compiled")
    ref = certify_many(faces, lo, hi, tau_ref, mu_ref)
    fast = certify_many(faces, lo, hi, tau_fast, mu_fast)
    # where Newton converges the two agree to rounding; where it does not (a wrongly read
    # structure) rounding decides where it goes, and neither result is certified
    assert ref.certified.mean() > 0.95
    assert np.mean(ref.certified == fast.certified) > 0.99
    both = ref.certified & fast.certified
    # (the torques of an optimum need not be unique: compare the qualities)
    np.testing.assert_allclose(fast.quality[both], ref.quality[both], atol=1e-13)


@pytest.mark.parametrize("degenerate", [False, True], ids=["random", "degenerate"])
@pytest.mark.parametrize("cutoff", [None, 0.2])
def test_compiled_class_optima_follow_the_numpy_reference(degenerate, cutoff, monkeypatch):
    """The fused kernel (start, interior point, structure, Newton, certificate), with the
    problems its multipliers leave uncertified finished by the NumPy steps (a few)."""
    finished = []
    numpy_finish = class_optimum._finish

    def counted(faces, lo, *args):
        finished.append(lo.shape[0])
        return numpy_finish(faces, lo, *args)

    angles, lo, hi = _with_degenerate_sets() if degenerate else (ANGLES, LO, HI)
    ok = np.flatnonzero(upper_bounds(angles)[0] < np.pi - 1e-12)
    margin, point = class_margins(angles[ok], lo[ok], hi[ok])
    rows, cls = np.nonzero(margin > 1e-12)
    sets = ok[rows]
    args = (angles[sets], lo[sets], hi[sets], np.where(cls == 0, 1.0, -1.0), point[rows, cls])
    cut = None if cutoff is None else np.full(sets.size, cutoff)
    ref = class_optima(*args, backend="numpy", cutoff=cut)
    monkeypatch.setattr(class_optimum, "_finish", counted)
    fast = class_optima(*args, backend="compiled", cutoff=cut)
    assert 0 < sum(finished) < 0.05 * sets.size  # the kernel settles the others itself
    certified = fast.certificates.certified
    assert certified.mean() > 0.4 and fast.retried.any()  # both ways out of the kernel occur
    assert np.mean(ref.certificates.certified == certified) > 0.99
    assert np.mean(ref.below_cutoff == fast.below_cutoff) > 0.99
    both = ref.certificates.certified & certified
    np.testing.assert_allclose(fast.quality[both], ref.quality[both], atol=1e-13)
    assert np.all(fast.upper_bound >= fast.quality - 1e-12)
    if cutoff is not None:
        assert fast.below_cutoff.any()
        below = fast.below_cutoff
        assert np.all(fast.upper_bound[below] == cutoff) and not certified[below].any()
        assert np.all(fast.quality[below] < cutoff)


def _with_degenerate_sets():
    """The seeded sets plus parallel and opposite edges, two contacts on one edge and ranges
    of zero width."""
    angles, lo, hi = ANGLES.copy(), LO.copy(), HI.copy()
    angles[:40, 1] = angles[:40, 0]  # two contacts on one edge
    angles[40:80, 2] = angles[40:80, 0] + np.pi  # opposite edges
    angles[80:120, 3] = angles[80:120, 1] + 2 * np.pi  # the same direction, another turn
    hi[120:160, 2] = lo[120:160, 2]  # a point contact
    return angles, lo, hi


def test_compiled_front_end_follows_the_numpy_reference():
    """Stages 1-2 (force space, face planes, closure classes) compiled ahead of time
    (``_front.pyx``, the generated C kernels) against NumPy."""
    angles, lo, hi = _with_degenerate_sets()
    for ref, fast in zip(bounds_and_case(angles), _front.bounds_and_case(angles), strict=True):
        np.testing.assert_allclose(fast, ref, atol=1e-15)
    planes, margin, point = _front.planes_and_margins(angles, lo, hi)
    ref_planes = face_planes(angles)
    for name in ("det_rows", "normal_rows", "normal_z"):
        np.testing.assert_allclose(
            getattr(planes, name), getattr(ref_planes, name), atol=1e-14, err_msg=name
        )
    ok = bounds_and_case(angles)[0] < np.pi - 1e-12  # where class_margins is defined
    ref_margin, _ = class_margins(angles[ok], lo[ok], hi[ok])
    np.testing.assert_allclose(margin[ok], ref_margin, atol=1e-13)
    assert 100 < (ref_margin > 1e-12).any(axis=1).sum() < ok.sum()  # both outcomes occur
    # the maximiser (ties may pick another one of equal value) attains the margin in the box
    p = point[ok]
    assert np.all((p >= lo[ok][:, None] - 1e-12) & (p <= hi[ok][:, None] + 1e-12))
    g = planes.det_rows[ok] / np.linalg.norm(planes.det_rows[ok], axis=2, keepdims=True)
    h = np.einsum("sclm,scm->scl", g[:, None] * np.array([1.0, -1.0])[None, :, None, None], p)
    np.testing.assert_allclose(h.min(axis=2), margin[ok], atol=1e-12)


def test_compiled_and_numpy_edge_optima_agree():
    ref = edge_optimal_contacts_many(ANGLES, LO, HI, backend="numpy")
    fast = edge_optimal_contacts_many(ANGLES, LO, HI, backend="compiled")
    np.testing.assert_allclose(fast.quality, ref.quality, atol=1e-12)
    assert fast.status == ref.status
    assert fast.certified[fast.quality > 0].all()


@pytest.mark.parametrize("cutoff", [None, 0.2, "per set"])
def test_the_compiled_driver_is_the_staged_steps(cutoff, monkeypatch):
    """``kernels/_edge_optimal.pyx`` (every stage of a set in one call) gives what the staged
    steps give, field by field, degenerate sets included; the sets it defers (a class its
    multipliers do not certify) go through the staged steps and are merged in."""
    angles, lo, hi = _with_degenerate_sets()
    edges = np.tile(np.arange(4), (len(angles), 1))
    edges[:40, 1] = 0  # the two contacts on one edge are on one edge
    edges[160:170] = (0, 0, 1, 1)  # two edges only
    cut = np.random.default_rng(3).uniform(0, 0.4, len(angles)) if cutoff == "per set" else cutoff
    staged = edge_optimal._staged_edge_optima
    deferred = []

    def spy(a, *args):
        deferred.append(len(a))
        return staged(a, *args)

    monkeypatch.setattr(edge_optimal, "_staged_edge_optima", spy)
    fast = edge_optimal_contacts_many(angles, lo, hi, edges, cutoff=cut, backend="compiled")
    assert 0 < sum(deferred) < 0.05 * len(angles)
    broadcast = None if cut is None else np.broadcast_to(cut, (len(angles),))
    ref = staged(angles, lo, hi, edges, "batched", "compiled", broadcast)
    assert fast.status == ref.status
    words = edge_optimal.STATUS
    seen = {key for key, word in words.items() if word in fast.status}
    assert {"optimal", "edges", "gap", "box"} | ({"below"} if cut is not None else set()) <= seen
    # the same C arithmetic on the same inputs (B^T B rounded alike): equal to the last bit
    for name in edge_optimal.BATCH_ARRAYS + ("upper_bound",):
        np.testing.assert_array_equal(getattr(fast, name), getattr(ref, name), err_msg=name)
    for name in edge_optimal.CERT_FIELDS:
        np.testing.assert_array_equal(
            getattr(fast.certificates, name), getattr(ref.certificates, name), err_msg=name
        )
    assert [fast.searched(k) for k in range(len(angles))] == [
        ref.searched(k) for k in range(len(angles))
    ]
    numpy = edge_optimal_contacts_many(angles, lo, hi, edges, cutoff=cut, backend="numpy")
    both = fast.certified & numpy.certified
    assert both.sum() > 100
    np.testing.assert_allclose(fast.quality[both], numpy.quality[both], atol=1e-12)


def test_class_upper_bound_is_never_below_the_class_optimum():
    """Against IPOPT in the same class, at the solver's optimum and at poor points."""
    sets, sign, faces, start = problems()
    lo, hi = LO[sets], HI[sets]
    ipm = interior_point(faces, lo, hi, start)
    mu = ipm.face_multipliers / ipm.face_multipliers.sum(axis=1, keepdims=True)
    at_optimum = class_upper_bound(faces, lo, hi, ipm.tau, mu)
    at_start = class_upper_bound(faces, lo, hi, start, np.full_like(mu, 0.25))
    q_ipm = faces.distances(ipm.tau).min(axis=1)
    for k in range(0, sets.size, 3):
        sol = _solver()(
            x0=np.append(ipm.tau[k], q_ipm[k]),
            p=np.append(ANGLES[sets[k]], sign[k]),
            lbx=np.append(lo[k], 0.0),
            ubx=np.append(hi[k], np.inf),
            lbg=0.0,
            ubg=np.inf,
        )
        tau = np.clip(np.array(sol["x"]).ravel()[:4], lo[k], hi[k])
        q_true = max(float(faces.take(np.array([k])).distances(tau[None]).min()), q_ipm[k])
        assert at_optimum[k] >= q_true - 1e-12, k
        assert at_start[k] >= q_true - 1e-12, k
    # at converged optima the bound is tight
    assert np.median(at_optimum[ipm.converged] - q_ipm[ipm.converged]) < 1e-10


def test_a_first_solve_loads_no_scipy_linalg():
    """The compiled interior point finds LAPACK in the OpenBLAS NumPy links (no import of
    scipy.linalg, a fresh process's 0.15-0.4 s): the bracket's search needs it."""
    import subprocess
    import sys
    from pathlib import Path

    if backend_in_use() != "compiled":
        pytest.skip("the compiled core is not built")
    code = (
        "import sys, warnings, formclosure as fc\n"
        "warnings.simplefilter('ignore')\n"
        "from formclosure.edge.kernels import _interior_point as ip\n"
        "part, _ = fc.read_part('examples/bracket.dxf')\n"
        "g = fc.optimal_grasp(part)\n"
        "print(g.status, ip.lapack_in_use(), 'scipy.linalg' in sys.modules,"
        " 'scipy.optimize' in sys.modules)"
    )
    code += "\nprint(repr(g.quality), g.edges, g.stats['solved'], g.stats['bounded'])"
    root = Path(__file__).resolve().parent.parent

    def run(**env):
        import os

        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              cwd=root, env={**os.environ, **env})  # fmt: skip
        return done.stdout.splitlines(), done.stderr

    (first, answer), err = run()
    status, lapack, linalg, optimize = first.split()
    assert status == "optimal" and optimize == "False", err
    if lapack == "numpy":  # (NumPy's wheels; another NumPy build falls back on SciPy's)
        assert linalg == "False"
    else:
        assert lapack == "scipy"
    # SciPy's LAPACK (another OpenBLAS build, 32-bit integers): the same steps, the same Q
    (first, other), err = run(FORMCLOSURE_LAPACK="scipy")
    assert first.split()[1:3] == ["scipy", "True"], err
    assert other == answer
