"""The (mu/rho + lambda) Evolution Strategy registration (thesis section 3.2.3)."""

import numpy as np
import pytest

from cinav.egomotion.evolution_strategy import (
    EvolutionStrategy,
    apply_transform,
    crossover,
    es_register,
)
from cinav.errors import ConfigError, InputError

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
    r = es_register(walls, apply_transform(walls, TRUE), rng=0)
    assert np.all(np.abs(r.transform[:2] - TRUE[:2]) < 3.0)
    assert abs(np.rad2deg(r.transform[2] - TRUE[2])) < 0.2
    assert r.evaluations == 30 + 20 * r.generations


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
