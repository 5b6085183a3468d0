"""The compiled physics step agrees with the numpy step (cinav.hose.physics)."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.errors import ConfigError
from cinav.hose import physics
from cinav.hose.physics import HoseSimulator, PhysicsParams
from cinav.hose.task import random_start

numba_only = pytest.mark.skipif(not physics.HAVE_NUMBA, reason="numba (cinav[fast]) not installed")


def _run(params, start, setpoints, backend):
    sim = HoseSimulator(start, params, random_state=0, backend=backend)
    states, saturated = [], 0
    for sp in setpoints:
        states.append(sim.step(sp, 5))
        saturated += int(np.count_nonzero(sim._sat_f) + np.count_nonzero(sim._sat_l))
    return states, saturated


@numba_only
@pytest.mark.parametrize("large_angle", [True, False])
def test_compiled_step_agrees_with_numpy(large_angle):
    rng = np.random.default_rng(5)
    params = PhysicsParams(large_angle_bending=large_angle)
    # random set-points, then the middle robot driving against the others: the hose goes
    # taut and the wheels' force limits enter the active set
    setpoints = [np.column_stack([rng.uniform(-0.15, 0.2, 3), rng.uniform(-1.5, 1.5, 3)])
                 for _ in range(15)]  # fmt: skip
    apart = np.array([[0.2, 0.0], [-0.2, 0.0], [0.2, 0.0]])
    setpoints += [apart] * 10 + [-apart] * 10
    start = random_start(3)
    ref, sat_ref = _run(params, start, setpoints, "numpy")
    got, sat_got = _run(params, start, setpoints, "numba")
    assert sat_ref > 0 and sat_got == sat_ref
    for a, b in zip(ref, got, strict=True):
        np.testing.assert_allclose(b.hose, a.hose, rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.robots, a.robots, rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.robot_velocity, a.robot_velocity, rtol=0, atol=1e-7)
        np.testing.assert_allclose(b.attachment_force, a.attachment_force, rtol=1e-6, atol=1e-6)
        assert b.t == a.t


@numba_only
def test_compiled_solvers_match_lapack():
    from scipy.linalg import lapack

    rng = np.random.default_rng(0)
    n = 41
    d = rng.uniform(2.0, 3.0, n - 1)
    off = rng.uniform(-1.0, 1.0, n - 2)
    off[3] = 5.0  # |off| > |diag|: dgtsv interchanges rows there
    b = rng.normal(size=n - 1)
    x, info = physics._nb_gtsv(off, d, off, b)
    ref = lapack.dgtsv(off, d, off, b)[3]
    assert info == 0
    np.testing.assert_allclose(x, ref, rtol=1e-12, atol=1e-12)
    a = np.diag(rng.uniform(3.0, 4.0, n))
    for k, scale in ((1, -0.8), (2, 0.3)):
        band = scale * rng.uniform(0.5, 1.0, n - k)
        a += np.diag(band, k) + np.diag(band, -k)
    ab = np.zeros((3, n))
    for k in range(3):
        ab[2 - k, k:] = np.diagonal(a, k)
    cb = ab.copy()
    assert physics._nb_pbtrf(cb) == 0
    np.testing.assert_allclose(cb, lapack.dpbtrf(ab, lower=0)[0], rtol=1e-12, atol=1e-14)
    rhs = rng.normal(size=(n, 2))
    np.testing.assert_allclose(physics._nb_pbtrs(cb, rhs), np.linalg.solve(a, rhs), rtol=1e-10)


def test_backend_is_checked():
    with pytest.raises(ConfigError, match="backend"):
        HoseSimulator(random_start(0), backend="gpu")
    assert HoseSimulator(random_start(0), backend="numpy").backend == "numpy"
