"""S-shape detection: folds by root finding, window, branches, phase boundary."""
import numpy as np
import pytest

from granshear import sshape as ss
from granshear import theory as th


def test_paper_cases():
    """Fig. 1: (0.99, 0.80) and (0.80, 0.95) have no S-shape; Fig. 2: (0.80, 0.99) has one."""
    assert ss.fold_points(0.99, 0.80) == []
    assert ss.fold_points(0.80, 0.95) == []
    f = ss.fold_points(0.80, 0.99)
    assert [p.kind for p in f] == ["max", "min"]
    assert f[0].T < f[1].T and f[0].gamma_dot > f[1].gamma_dot and f[0].eta < f[1].eta
    lo, hi = ss.bistable_window(0.80, 0.99)
    assert (lo, hi) == (f[1].gamma_dot, f[0].gamma_dot)
    assert 0.05 < hi / lo - 1 < 0.10  # the window is ~8% wide


@pytest.mark.parametrize("e1,e2", [(0.8, 0.99), (0.5, 0.97), (0.3, 0.99), (0.9, 0.999)])
def test_folds_are_stationary_points_of_gamma_dot(e1, e2):
    for f in ss.fold_points(e1, e2):
        assert abs(float(th.dlog_gamma_dot_dlog_T(e1, e2, f.T))) < 1e-10
        # a true extremum of γ̇(T): both neighbours lie on the same side
        g = th.steady_state(e1, e2, f.T * np.exp([-1e-3, 1e-3])).gamma_dot
        if f.kind == "max":
            assert np.all(g < f.gamma_dot)
        else:
            assert np.all(g > f.gamma_dot)
        st = th.steady_state(e1, e2, f.T)
        assert f.eta == pytest.approx(float(st.eta), rel=1e-15)


def test_fold_location_does_not_depend_on_scan_density():
    ref = ss.fold_log_T(0.8, 0.99, n_scan=2001)
    for n in (11, 21, 41, 161):
        np.testing.assert_allclose(ss.fold_log_T(0.8, 0.99, n_scan=n), ref, atol=1e-11)


def test_close_fold_pair_found_between_scan_points():
    """Just above the cusp the two folds are far closer than the scan spacing; the local-minimum
    refinement still finds both."""
    e2c = ss.critical_e2(0.8)
    e2 = e2c + 1e-5
    lt = ss.fold_log_T(0.8, e2, n_scan=21)
    assert len(lt) == 2 and 0 < lt[1] - lt[0] < (np.log(1e4) - np.log(1e-4)) / 20
    assert ss.fold_log_T(0.8, e2c - 1e-5, n_scan=21) == []


def test_no_s_shape_for_e1_above_e2():
    """The paper: S-shapes need e1 < e2. γ̇(T) is monotonic for every e1 >= e2 on a grid."""
    e = np.linspace(0.1, 1.0, 19)
    n = ss.classify(e, e)
    for i, a in enumerate(e):
        for j, b in enumerate(e):
            if a >= b and not (a == 1 and b == 1):
                assert n[i, j] == 0, (a, b)
    assert n[-1, -1] == -1


def test_critical_e2_is_a_cusp_to_1e_minus_6():
    for e1 in (0.3, 0.5, 0.8, 0.95):
        c = ss.critical_e2(e1)
        assert e1 < c < 1
        assert len(ss.fold_points(e1, c + 1e-6)) == 2
        assert len(ss.fold_points(e1, c - 1e-6)) == 0
        assert abs(ss.min_slope(e1, c)) < 1e-9


def test_critical_e2_none_where_no_boundary():
    assert ss.critical_e2(1.0) is None


def test_phase_boundary_independent_of_phi():
    e1 = [0.5, 0.8]
    a = ss.phase_boundary(e1, phi=0.01)
    b = ss.phase_boundary(e1, phi=0.2)
    np.testing.assert_allclose(a.e2_critical, b.e2_critical, rtol=0, atol=1e-12)
    # but γ̇ of the folds scales with n
    fa, fb = ss.fold_points(0.8, 0.99, 0.01), ss.fold_points(0.8, 0.99, 0.2)
    assert fb[0].gamma_dot / fa[0].gamma_dot == pytest.approx(20.0, rel=1e-12)
    assert fb[0].eta == pytest.approx(fa[0].eta, rel=1e-12)


def test_e2_equal_one_has_a_single_fold():
    """e2 = 1: hot collisions are elastic, γ̇ → 0 as T → ∞, one maximum of γ̇(T)."""
    f = ss.fold_points(0.8, 1.0)
    assert [p.kind for p in f] == ["max"]
    assert ss.bistable_window(0.8, 1.0) is None


def test_branches_split_at_the_folds():
    b = ss.branches(0.8, 0.99, n=50)
    f = ss.fold_points(0.8, 0.99)
    assert set(b) == {"lower", "unstable", "upper"}
    assert b["lower"].T[-1] == pytest.approx(f[0].T) and b["upper"].T[0] == pytest.approx(f[1].T)
    assert np.all(np.diff(b["lower"].gamma_dot) > 0)
    assert np.all(np.diff(b["unstable"].gamma_dot) < 0)
    assert np.all(np.diff(b["upper"].gamma_dot) > 0)
    assert set(ss.branches(0.99, 0.8)) == {"lower"}


def test_bad_input():
    with pytest.raises(ValueError, match="phi"):
        ss.fold_points(0.8, 0.99, phi=-1)
    with pytest.raises(ValueError, match="e2 must be in"):
        ss.fold_points(0.8, 1.5)
    with pytest.raises(ValueError, match="elastic"):
        ss.fold_points(1.0, 1.0)


def test_layers_read_bottom_up():
    """restitution -> theory -> sshape: no module imports one above it, at any depth of its code
    (a local import inside a function counts), and importing the theory loads no sshape."""
    import ast
    import subprocess
    import sys
    from pathlib import Path

    import granshear

    pkg = Path(granshear.__file__).parent
    above = {"restitution": {"theory", "sshape", "dynamics"}, "theory": {"sshape", "dynamics"},
             "sshape": {"dynamics"}}
    for mod, forbidden in above.items():
        tree = ast.parse((pkg / f"{mod}.py").read_text())
        names = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                names.add((node.module or "").split(".")[-1])
                names.update(a.name for a in node.names)
            elif isinstance(node, ast.Import):
                names.update(a.name.split(".")[-1] for a in node.names)
        assert not names & forbidden, (mod, names & forbidden)
    out = subprocess.run([sys.executable, "-c", "import sys, granshear.theory; "
                          "print(sorted(m for m in sys.modules if m.startswith('granshear')))"],
                         capture_output=True, text=True, check=True).stdout
    assert "granshear.sshape" not in out and "granshear.theory" in out
