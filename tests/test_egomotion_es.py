"""The (mu/rho + lambda) Evolution Strategy registration (thesis section 3.2.3)."""

import numpy as np
import pytest

from cinav.egomotion._es_kernels import HAVE_NUMBA, build_grid
from cinav.egomotion.evolution_strategy import (
    EvolutionStrategy,
    apply_transform,
    crossover,
    es_register,
    matching_fitness,
    rotation_matrix,
    transform_matrix,
)
from cinav.errors import ConfigError, InputError

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is an optional extra")

TRUE = np.array([120.0, -40.0, np.deg2rad(3.0)])


@pytest.fixture(scope="module")
def walls():
    """200 codevectors on an L of two walls (mm), with 5 mm noise."""
    rng = np.random.default_rng(1)
    a = np.c_[rng.uniform(0, 3000, 100), np.full(100, 2000.0)]
    b = np.c_[np.full(100, 3000.0), rng.uniform(0, 2000, 100)]
    return np.r_[a, b] + rng.normal(0, 5, (200, 2))


def test_apply_transform_convention():
    p = np.array([[1.0, 0.0, 7.0]])
    out = apply_transform(p, [10.0, 20.0, np.pi / 2])
    np.testing.assert_allclose(out, [[10.0, 21.0, 7.0]], atol=1e-12)
    many = apply_transform(p, np.array([[0, 0, 0], [1.0, 0, 0]]))
    assert many.shape == (2, 1, 3)


def test_recovers_known_planar_motion(walls):
    # with the fixed σ of 10 mm, 300 generations leave a few mm: about 1 seed in 20 ends
    # 3-4 mm off, so the claim is checked over five seeds
    errs, angles = [], []
    for seed in range(5):
        r = es_register(walls, apply_transform(walls, TRUE), rng=seed)
        errs.append(np.abs(r.transform[:2] - TRUE[:2]).max())
        angles.append(abs(np.rad2deg(r.transform[2] - TRUE[2])))
        assert r.evaluations == 30 + 20 * r.generations
    assert np.median(errs) < 2.0 and max(errs) < 5.0
    assert max(angles) < 0.2


def test_recovers_motion_in_3d_and_with_mean_fitness(walls):
    rng = np.random.default_rng(2)
    src = np.c_[walls, rng.uniform(0, 2000, len(walls))]
    r = es_register(src, apply_transform(src, TRUE), rng=1, fitness="mean")
    assert np.all(np.abs(r.transform[:2] - TRUE[:2]) < 3.0)
    assert abs(np.rad2deg(r.transform[2] - TRUE[2])) < 0.2


def test_resampled_target_codebook_within_a_few_mm(walls):
    # target walls sampled independently: no exact point correspondences
    rng = np.random.default_rng(5)
    a = np.c_[rng.uniform(0, 3000, 300), np.full(300, 2000.0)]
    b = np.c_[np.full(300, 3000.0), rng.uniform(0, 2000, 300)]
    cloud = apply_transform(np.r_[a, b], TRUE)
    r = es_register(walls, cloud[::3], rng=0, target_cloud=cloud)
    assert np.all(np.abs(r.transform[:2] - TRUE[:2]) < 10.0)
    assert abs(np.rad2deg(r.transform[2] - TRUE[2])) < 0.4


def test_crossover_is_figure_3_7():
    p1 = np.array([1.0, 2.0, 0.3])
    p2 = np.array([-4.0, -5.0, -0.6])
    o1, o2 = crossover(p1, p2)
    np.testing.assert_array_equal(o1, [1.0, -5.0, 0.3])
    np.testing.assert_array_equal(o2, [-4.0, 2.0, -0.6])
    # row-wise on many couples, parents untouched
    o1m, o2m = crossover(np.stack([p1, p2]), np.stack([p2, p1]))
    np.testing.assert_array_equal(o1m, [[1.0, -5.0, 0.3], [-4.0, 2.0, -0.6]])
    np.testing.assert_array_equal(o2m, [[-4.0, 2.0, -0.6], [1.0, -5.0, 0.3]])
    np.testing.assert_array_equal(p1, [1.0, 2.0, 0.3])


def test_plus_selection_never_worsens_best(walls):
    r = es_register(walls, apply_transform(walls, TRUE), rng=3, max_generations=100)
    assert len(r.history) == r.generations + 1
    assert np.all(np.diff(r.history) <= 0)
    assert r.history[-1] < r.history[0]
    assert r.fitness == r.history[-1]


def test_stopping_rule_triggers(walls):
    small = (0.3, 0.3, 2e-4)
    r = es_register(walls, walls, rng=0, sigma=small, max_generations=2000)
    assert r.converged and r.generations < 2000
    xy = r.parents[:, :2]
    assert np.max(np.linalg.norm(xy[:, None] - xy[None], axis=-1)) < 1.0
    assert np.ptp(r.parents[:, 2]) <= 1e-3
    # and without it the run goes to max_generations
    r2 = es_register(walls, apply_transform(walls, TRUE), rng=0, max_generations=5)
    assert not r2.converged and r2.generations == 5


def test_same_seed_same_result(walls):
    tgt = apply_transform(walls, TRUE)
    a = es_register(walls, tgt, rng=7, max_generations=50)
    b = es_register(walls, tgt, rng=7, max_generations=50)
    c = es_register(walls, tgt, rng=8, max_generations=50)
    np.testing.assert_array_equal(a.transform, b.transform)
    np.testing.assert_array_equal(a.history, b.history)
    assert not np.array_equal(a.transform, c.transform)
    e1 = EvolutionStrategy(max_generations=50, random_state=7).register(walls, tgt)
    np.testing.assert_array_equal(e1.transform, a.transform)


def test_bad_input_raises(walls):
    with pytest.raises(ConfigError):
        es_register(walls, walls, fitness="max")
    with pytest.raises(ConfigError):
        es_register(walls, walls, n_offspring=7)
    with pytest.raises(InputError):
        es_register(walls, np.c_[walls, walls[:, 0]])
    with pytest.raises(ConfigError):
        es_register(walls, walls, backend="gpu")
    with pytest.raises(ConfigError):
        es_register(walls, walls, dof=4)
    with pytest.raises(InputError):  # 6-DoF needs (n, 3) points
        es_register(walls, walls, dof=6)
    with pytest.raises(ConfigError):  # a planar sigma for a 6-DoF search
        es_register(np.c_[walls, walls[:, 0]], np.c_[walls, walls[:, 0]], dof=6, sigma=(1, 1, 1))


@pytest.fixture(scope="module")
def corner():
    """450 points on three planes of a room corner (mm), in a camera frame."""
    rng = np.random.default_rng(0)
    n = 150
    a = np.c_[rng.uniform(0, 2000, n), rng.uniform(-1000, 1000, n), np.full(n, 3000.0)]
    b = np.c_[np.full(n, 2000.0), rng.uniform(-1000, 1000, n), rng.uniform(1000, 3000, n)]
    c = np.c_[rng.uniform(0, 2000, n), np.full(n, -1000.0), rng.uniform(1000, 3000, n)]
    return np.r_[a, b, c]


SMALL_6DOF = np.array([5.0, -3.0, 4.0, *np.deg2rad([0.3, -0.2, 0.4])])


def test_rotation_matrix_is_scipy_extrinsic_xyz():
    from scipy.spatial.transform import Rotation

    h = np.array([1.0, 2.0, 3.0, 0.1, -0.2, 0.3])
    want = Rotation.from_euler("xyz", h[3:]).as_matrix()
    np.testing.assert_allclose(rotation_matrix(h), want, atol=1e-15)
    m = transform_matrix(h)
    np.testing.assert_allclose(m[:3, :3], want, atol=1e-15)
    np.testing.assert_array_equal(m[:3, 3], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(m[3], [0, 0, 0, 1])
    p = np.array([[10.0, -20.0, 30.0], [1.0, 2.0, 3.0]])
    np.testing.assert_allclose(apply_transform(p, h), p @ want.T + h[:3], atol=1e-12)


def test_transform_matrix_planar_is_eq_3_2():
    m = transform_matrix([10.0, 20.0, np.pi / 2])
    np.testing.assert_allclose(m @ [1.0, 0.0, 7.0, 1.0], [10.0, 21.0, 7.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(m[:3, :3] @ [1.0, 0.0, 0.0], apply_transform(
        np.array([[1.0, 0.0, 0.0]]), [0.0, 0.0, np.pi / 2])[0], atol=1e-12)  # fmt: skip


def test_crossover_6dof_alternates_traits():
    o1, o2 = crossover(np.arange(6.0), np.arange(10.0, 16.0))
    np.testing.assert_array_equal(o1, [0, 11, 2, 13, 4, 15])
    np.testing.assert_array_equal(o2, [10, 1, 12, 3, 14, 5])


def test_bruteforce_fitness_equals_kdtree(walls):
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(4)
    hs = TRUE + rng.normal(0, 1, (7, 3)) * [30.0, 30.0, 0.02]
    tgt = apply_transform(walls, TRUE)
    kd = matching_fitness(walls, cKDTree(tgt), hs)
    bf = matching_fitness(walls, tgt, hs)
    np.testing.assert_allclose(bf, kd, rtol=0, atol=1e-9)
    kd_mean = matching_fitness(walls, cKDTree(tgt), hs, fitness="mean")
    np.testing.assert_allclose(matching_fitness(walls, tgt, hs, fitness="mean"), kd_mean, atol=1e-9)
    a = es_register(walls, tgt, rng=2, max_generations=20, backend="numpy")
    b = es_register(walls, tgt, rng=2, max_generations=20, backend="bruteforce")
    np.testing.assert_allclose(b.history, a.history, atol=1e-9)
    np.testing.assert_allclose(b.transform, a.transform, atol=1e-9)


@needs_numba
@pytest.mark.parametrize("fitness", ["median", "mean"])
def test_numba_and_numpy_backends_agree(walls, fitness):
    tgt = apply_transform(walls, TRUE)
    a = es_register(walls, tgt, rng=11, fitness=fitness, max_generations=120, backend="numpy")
    b = es_register(walls, tgt, rng=11, fitness=fitness, max_generations=120, backend="numba")
    assert a.generations == b.generations and a.converged == b.converged
    np.testing.assert_allclose(b.history, a.history, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.parents, a.parents, rtol=0, atol=1e-9)
    # with a dense target cloud, 3-D points and the stopping rule reached
    rng = np.random.default_rng(3)
    src = np.c_[walls, rng.uniform(0, 100, len(walls))]
    cloud = np.r_[src, src + rng.normal(0, 3, src.shape), src + rng.normal(0, 3, src.shape)]
    small = (0.3, 0.3, 2e-4)
    kw = dict(rng=5, fitness=fitness, sigma=small, max_generations=900, target_cloud=cloud)
    c = es_register(src, src, backend="numpy", **kw)
    d = es_register(src, src, backend="numba", **kw)
    assert c.converged and d.converged and c.generations == d.generations
    np.testing.assert_allclose(d.transform, c.transform, rtol=0, atol=1e-9)


@needs_numba
def test_grid_nearest_neighbour_is_exact():
    from scipy.spatial import cKDTree

    from cinav.egomotion._es_kernels import nn_dist

    rng = np.random.default_rng(0)
    clouds = (
        rng.uniform(0, 1000, (500, 3)),
        np.c_[rng.uniform(0, 3000, 300), np.zeros(300)],
        np.c_[rng.uniform(0, 10, 50), rng.uniform(0, 10, 50), np.full(50, 5.0)],
    )
    for pts in clouds:
        # queries near the points (candidate lists) and far from them (ring search)
        q = np.r_[pts[:200] + rng.normal(0, 5, pts[:200].shape),
                  rng.uniform(-500, 3500, (400, pts.shape[1]))]  # fmt: skip
        want, _ = cKDTree(pts).query(q)
        q3 = np.c_[q, np.zeros((len(q), 3 - q.shape[1]))]
        for lists in (True, False):
            g = build_grid(pts, lists=lists)
            assert (len(g.cbeg) > 0) == lists
            got = [np.sqrt(nn_dist(*p, *g.args, 0)[0]) for p in q3]
            np.testing.assert_allclose(got, want, rtol=1e-12)


def test_6dof_recovers_small_hand_held_motion(corner):
    sig = (2.0, 2.0, 2.0, *np.deg2rad([0.05, 0.05, 0.05]))
    r = es_register(corner, apply_transform(corner, SMALL_6DOF), rng=0, dof=6, sigma=sig)
    assert r.transform.shape == (6,) and r.parents.shape == (10, 6)
    assert np.all(np.abs(r.transform[:3] - SMALL_6DOF[:3]) < 3.0)
    assert np.all(np.rad2deg(np.abs(r.transform[3:] - SMALL_6DOF[3:])) < 0.1)
    assert r.evaluations == 30 + 20 * r.generations


@needs_numba
def test_6dof_backends_agree(corner):
    tgt = apply_transform(corner, SMALL_6DOF)
    a = es_register(corner, tgt, rng=1, dof=6, max_generations=60, backend="numpy")
    b = es_register(corner, tgt, rng=1, dof=6, max_generations=60, backend="numba")
    np.testing.assert_allclose(b.history, a.history, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.transform, a.transform, rtol=0, atol=1e-9)


def test_6dof_stopping_rule_uses_every_angle(corner):
    tiny = (0.2, 0.2, 0.2, 1e-4, 1e-4, 1e-4)
    r = es_register(corner, corner, rng=0, dof=6, sigma=tiny, max_generations=3000)
    assert r.converged
    t = r.parents[:, :3]
    assert np.max(np.linalg.norm(t[:, None] - t[None], axis=-1)) < 1.0
    assert np.all(np.ptp(r.parents[:, 3:], axis=0) <= 1e-3)


@needs_numba
@pytest.mark.parametrize("dim", [2, 3])
def test_numba_fitness_equals_kdtree_fitness_near_and_far(walls, dim):
    from scipy.spatial import cKDTree

    from cinav.egomotion._es_kernels import fitness_batch

    rng = np.random.default_rng(9)
    src = walls if dim == 2 else np.c_[walls, rng.uniform(0, 300, len(walls))]
    tgt = apply_transform(src, TRUE)
    # candidates from the truth to a metre and 20° away: list and ring-search paths
    hs = TRUE + rng.normal(0, 1, (60, 3)) * np.r_[np.geomspace(1, 1000, 60)[:, None]] * [
        1.0, 1.0, 3.5e-4]  # fmt: skip
    g = build_grid(tgt)
    src3 = np.c_[src, np.zeros((len(src), 3 - dim))]
    for med, name in ((True, "median"), (False, "mean")):
        got = fitness_batch(src3, dim, hs, 3, med, *g.args)
        want = matching_fitness(src, cKDTree(tgt), hs, fitness=name)
        np.testing.assert_allclose(got, want, rtol=1e-12)


@pytest.mark.parametrize("sigma0", [None, (60.0, 60.0, np.deg2rad(8.5))])
def test_initial_population_is_mutated_with_initial_sigma(walls, sigma0):
    """Step 4: H_0 is the null hypothesis mutated by N(0, σ_0); σ_0 is the mutation σ unless
    ``initial_sigma`` is given. With μ = 30 and no generation the parents are H_0 itself."""
    r = es_register(walls, walls, rng=3, mu=30, max_generations=0, initial_sigma=sigma0)
    want = np.array((10.0, 10.0, np.deg2rad(0.5)) if sigma0 is None else sigma0)
    spread = r.parents.std(axis=0)
    assert r.parents.shape == (30, 3)
    np.testing.assert_allclose(spread, want, rtol=0.35)
    es = EvolutionStrategy(initial_sigma=sigma0, max_generations=0, mu=30, random_state=3)
    np.testing.assert_array_equal(
        np.sort(es.register(walls, walls).parents, 0), np.sort(r.parents, 0)
    )


def test_wide_initial_population_reaches_a_17_degree_turn(walls):
    """A turn as large as the thesis capture's 17° with a 120 mm step, from the null
    hypothesis and a wide initial population: the search still refines to the true step
    (on these clean walls the narrow σ_0 gets there too; the walk's frames, where it does
    not, are in ``test_egomotion_causes.py``)."""
    true = np.array([-120.0, 20.0, np.deg2rad(-17.0)])
    target = apply_transform(walls, true)
    for seed in range(3):
        r = es_register(walls, target, rng=seed, max_generations=100,
                        initial_sigma=(60.0, 60.0, np.deg2rad(8.5)))  # fmt: skip
        assert abs(np.rad2deg(r.transform[2] - true[2])) < 0.5
        assert np.abs(r.transform[:2] - true[:2]).max() < 10.0


def test_bad_initial_sigma_raises(walls):
    with pytest.raises(ConfigError, match="sigma"):
        es_register(walls, walls, initial_sigma=(1.0, 1.0))
    with pytest.raises(ConfigError, match="sigma"):
        es_register(walls, walls, initial_sigma=(1.0, -1.0, 0.1))
