"""EIHA on a real walk: PCA features of GardensPoint day_left (skipped without the data).

The measurement behind the choice of recall test (cinav.lattice.endmembers docstring): the
endmember count falls as α grows and reaches the thesis's range of roughly 5–30, while the
literal reading of algorithm A.1 keeps most frames as endmembers.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from PIL import Image
from sklearn.decomposition import PCA

from cinav.lattice import EIHA, OnlineEIHA, is_lattice_independent


@pytest.fixture(scope="module")
def day_left(gardens_point):
    files = sorted((gardens_point / "day_left").glob("*.jpg"))
    assert len(files) == 200
    return np.stack(
        [
            np.asarray(Image.open(f).convert("L").resize((160, 90), Image.BILINEAR), float)
            for f in files
        ]
    )


@pytest.mark.parametrize("n_components", [20, 50])
def test_endmember_count_falls_with_alpha_into_the_thesis_range(day_left, n_components):
    P = PCA(n_components, random_state=0).fit_transform(day_left.reshape(200, -1))
    alphas = [1.0, 1.5, 2.0, 2.5, 3.0, 4.0]
    means = []
    for a in alphas:
        runs = [EIHA(alpha=a, random_state=s).fit(P) for s in range(3)]
        assert all(is_lattice_independent(r.endmembers_) for r in runs)
        means.append(np.mean([r.n_endmembers_ for r in runs]))
    assert all(b <= a for a, b in itertools.pairwise(means)), means
    assert means[0] > 3 * means[-1], means
    in_range = [a for a, m in zip(alphas, means, strict=True) if 5 <= m <= 30]
    assert in_range, f"no α gives 5–30 endmembers: {dict(zip(alphas, means, strict=True))}"
    # the literal reading, at the α that lands in range, keeps several times more
    a = in_range[0]
    literal = EIHA(alpha=a, recall="memory", random_state=0).fit(P).n_endmembers_
    assert literal > 3 * means[alphas.index(a)]


def test_online_eiha_on_dct_features(day_left):
    from scipy.fft import dctn

    F = np.stack([dctn(im, norm="ortho")[:10, :10].ravel() for im in day_left])
    counts = [OnlineEIHA(alpha=a).fit(F).n_endmembers_ for a in (0.5, 1.0, 2.0)]
    assert counts[0] > counts[1] > counts[2] >= 2
    assert 5 <= counts[1] <= 60
