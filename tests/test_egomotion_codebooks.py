"""Neural Gas, SOM and the k-means baseline (thesis appendix B.1-B.2)."""

import numpy as np
import pytest

from cinav.egomotion.neural_gas import KMeansCodebook, NeuralGas, neural_gas, quantization_error
from cinav.egomotion.som import SOM, som
from cinav.errors import ConfigError


@pytest.fixture(scope="module")
def two_planes():
    rng = np.random.default_rng(0)
    n = 1000
    a = np.c_[rng.uniform(0, 1000, (n, 2)), np.zeros(n)]
    b = np.c_[rng.uniform(0, 1000, (n, 2)), np.full(n, 600.0)]
    return np.r_[a, b]


def _between(cb, tol=50.0):
    z = cb[:, 2]
    return int(((z > tol) & (z < 600 - tol)).sum())


@pytest.mark.parametrize("mode", ["online", "batch"])
def test_neural_gas_puts_no_node_between_planes_but_som_does(two_planes, mode):
    ng = NeuralGas(49, mode=mode, random_state=0).fit(two_planes).codebook_
    sm = SOM((7, 7), random_state=0).fit(two_planes).codebook_
    assert ng.shape == sm.shape == (49, 3)
    assert _between(ng) <= 1
    assert _between(sm) >= _between(ng) + 4


@pytest.mark.parametrize("mode", ["online", "batch"])
def test_neural_gas_quantisation_error_close_to_kmeans(two_planes, mode):
    km = KMeansCodebook(50, random_state=0).fit(two_planes).quantization_error_
    ng = NeuralGas(50, mode=mode, random_state=0).fit(two_planes)
    assert ng.quantization_error_ < 1.2 * km
    # and far better than the initial random samples
    rng = np.random.default_rng(0)
    init = two_planes[rng.choice(len(two_planes), 50, replace=False)]
    assert ng.quantization_error_ < 0.9 * quantization_error(two_planes, init)


@pytest.mark.parametrize(
    "est",
    [
        NeuralGas(20, mode="online", n_epochs=2, random_state=3),
        NeuralGas(20, mode="batch", random_state=3),
        SOM((4, 5), n_epochs=2, random_state=3),
        KMeansCodebook(20, random_state=3),
    ],
)
def test_estimator_contract_fit_returns_self_and_is_seeded(two_planes, est):
    from sklearn.base import clone

    assert est.fit(two_planes) is est
    again = clone(est).fit(two_planes)
    np.testing.assert_array_equal(est.codebook_, again.codebook_)
    other = clone(est).set_params(random_state=4).fit(two_planes)
    assert not np.array_equal(est.codebook_, other.codebook_)


def test_function_twins_match_classes(two_planes):
    np.testing.assert_array_equal(
        neural_gas(two_planes, 10, mode="batch", random_state=1),
        NeuralGas(10, mode="batch", random_state=1).fit(two_planes).codebook_,
    )
    np.testing.assert_array_equal(
        som(two_planes, (3, 3), n_epochs=1, random_state=1),
        SOM((3, 3), n_epochs=1, random_state=1).fit(two_planes).codebook_,
    )


def test_online_single_step_follows_eq_b5():
    # two codevectors, one sample: the nearest moves by eps, the other by eps*exp(-1/lam)
    w0 = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    from cinav.egomotion import neural_gas as mod

    v = np.array([[2.0, 0.0, 0.0]])
    w = mod._online(v, w0.copy(), 1, (0.5, 0.5), (2.0, 2.0), np.random.default_rng(0))
    np.testing.assert_allclose(w[0], 0.5 * v[0])
    np.testing.assert_allclose(w[1], w0[1] + 0.5 * np.exp(-0.5) * (v[0] - w0[1]))


def test_bad_parameters_raise(two_planes):
    with pytest.raises(ConfigError):
        NeuralGas(10, mode="nope").fit(two_planes)
    with pytest.raises(ConfigError):
        NeuralGas(0).fit(two_planes)


def test_batch_neural_gas_never_returns_nan_codevectors():
    # found on a simulated ToF frame: with λ decayed to 0.01 a codevector that is no sample's
    # near winner gets zero weight (0/0) — it must keep its place instead
    from cinav.egomotion.neural_gas import NeuralGas
    from cinav.simulate.tof_walk import simulate_tof_travel
    from cinav.tof.reliability import filter_points

    t = simulate_tof_travel("125", "cw", 0, max_frames=38)
    i = 37  # a frame facing the far wall: 121 reliable points for 100 codevectors
    _, robot = filter_points(t.amplitudes[i], t.distances[i], t.x[i], t.y[i], t.z[i])
    cb = NeuralGas(100, mode="batch", n_epochs=10, random_state=i).fit(robot[:, :2]).codebook_
    assert np.isfinite(cb).all()


needs_numba = pytest.mark.skipif(
    not __import__("cinav.egomotion._es_kernels", fromlist=["HAVE_NUMBA"]).HAVE_NUMBA,
    reason="numba is an optional extra",
)


@pytest.fixture(scope="module")
def big_two_planes():
    rng = np.random.default_rng(7)
    n = 5000
    a = np.c_[rng.uniform(0, 1000, (n, 2)), np.zeros(n)]
    b = np.c_[rng.uniform(0, 1000, (n, 2)), np.full(n, 600.0)]
    return np.r_[a, b]


@pytest.mark.parametrize("mode", ["online", "batch"])
def test_subsampled_neural_gas_still_puts_no_node_between_planes(big_two_planes, mode):
    ng = NeuralGas(49, mode=mode, max_samples=1000, random_state=0).fit(big_two_planes)
    assert ng.n_samples_fit_ == 1000
    assert _between(ng.codebook_) <= 1
    # and the subsample costs little quantisation error on the whole cloud
    full = NeuralGas(49, mode="batch", max_samples=None, random_state=0).fit(big_two_planes)
    assert full.n_samples_fit_ == len(big_two_planes)
    qe_sub = quantization_error(big_two_planes, ng.codebook_)
    assert qe_sub < 1.1 * quantization_error(big_two_planes, full.codebook_)


@needs_numba
@pytest.mark.parametrize("mode", ["online", "batch"])
def test_numba_and_numpy_neural_gas_agree(two_planes, mode):
    kw = dict(mode=mode, n_epochs=3 if mode == "online" else 10, max_samples=800, random_state=2)
    a = NeuralGas(30, backend="numpy", **kw).fit(two_planes).codebook_
    b = NeuralGas(30, backend="numba", **kw).fit(two_planes).codebook_
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-9)


def test_batch_rank_truncation_keeps_every_non_negligible_rank():
    from cinav.egomotion import neural_gas as mod

    lams = np.array([50.0, 2.0, 0.01])
    kmax = mod._kmax(lams, 100)
    np.testing.assert_array_equal(kmax, [100, 42, 1])
    # the first dropped rank has a negligible weight, the last kept one does not
    assert np.exp(-kmax[1] / lams[1]) < mod.RANK_TOL <= np.exp(-(kmax[1] - 1) / lams[1])


def test_warm_start_from_a_previous_codebook(two_planes):
    first = NeuralGas(20, mode="batch", max_samples=None, random_state=0).fit(two_planes)
    # a warm start with a small λ only refines: the codebook barely moves, no random init
    again = NeuralGas(20, mode="batch", n_epochs=3, lam=(0.5, 0.01), init=first.codebook_,
                      max_samples=None, random_state=1).fit(two_planes)  # fmt: skip
    assert np.abs(again.codebook_ - first.codebook_).max() < 50.0
    qe_first = quantization_error(two_planes, first.codebook_)
    assert quantization_error(two_planes, again.codebook_) <= 1.05 * qe_first
    with pytest.raises(Exception, match="init"):
        NeuralGas(20, init=np.zeros((19, 3))).fit(two_planes)


def test_bad_max_samples_and_backend_raise(two_planes):
    with pytest.raises(ConfigError):
        NeuralGas(10, max_samples=5).fit(two_planes)
    with pytest.raises(ConfigError):
        NeuralGas(10, backend="gpu").fit(two_planes)
