"""Saved place maps and the live localiser (issue 17): round trips, bad files, the offline twin."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from cinav.errors import CinavError, DatasetError, InputError
from cinav.places.filters import OnlineVoteFilter, vote_filter
from cinav.places.localiser import Localiser, build_map, localise
from cinav.places.map_file import FORMAT_VERSION, MAP_METHODS, PlaceMap
from cinav.places.view_memory import DualLHAMMemory, map_unsupervised


def _scenes(n=12, seed=0, shape=(60, 160)):
    """Blocky scenes and darker, noisy copies of them (a second pass over the same places)."""
    rng = np.random.default_rng(seed)
    ref = [np.kron(rng.uniform(30, 220, (6, 16)), np.ones((10, 10)))[: shape[0], : shape[1]]
           for _ in range(n)]  # fmt: skip
    qry = [np.clip(r + rng.normal(0, 3, r.shape), 0, 255) for r in ref]
    return [r.astype(np.uint8) for r in ref], [q.astype(np.uint8) for q in qry]


def _options(method):
    if method == "lham":
        return {"tolerance": 0.3, "luminosity_tolerance": None}
    if method in ("pca", "convex"):
        return {"frames_per_landmark": 2, "n_components": 6}
    return {}


@pytest.mark.parametrize("method", MAP_METHODS)
def test_saved_map_gives_the_same_recognitions_bit_for_bit(method, tmp_path):
    ref, qry = _scenes()
    pos = np.random.default_rng(1).normal(size=(len(ref), 3))
    m = build_map(ref, method, positions=pos, keep_views=True, **_options(method))
    path = m.save(tmp_path / "m.npz")
    back = PlaceMap.load(path, method=method)
    assert back.n_places == m.n_places and back.params == m.params
    np.testing.assert_array_equal(back.views, m.views)
    a, b = localise(m, qry), localise(back, qry)
    assert [(s.place, s.outcome, s.score) for s in a] == [(s.place, s.outcome, s.score) for s in b]
    if method not in ("dct-online",):
        # a noisy copy of each place is recognised at it (dct-online keeps few landmarks)
        assert np.mean([s.place == i for i, s in enumerate(a)]) >= 0.75
    assert all(s.pose is not None for s in a if s.place >= 0)


def test_lham_map_matches_the_memory_and_the_lattice_outputs():
    ref, qry = _scenes()
    mem = DualLHAMMemory(tolerance=0.3, luminosity_tolerance=None).fit(ref)
    m = build_map(ref, "lham", tolerance=0.3, luminosity_tolerance=None)
    again = DualLHAMMemory.from_arrays(
        {k.removeprefix("lham_"): v for k, v in m.arrays.items()}, **mem.get_params()
    )
    for q in qry:
        np.testing.assert_array_equal(mem.recognise(q), again.recognise(q))
        np.testing.assert_array_equal(mem.lattice_outputs(q)[0], again.lattice_outputs(q)[0])


def test_map_carries_poses_covariances_and_edges_for_slam(tmp_path):
    ref, _ = _scenes(n=4)
    m = build_map(ref, "hog", positions=np.arange(12.0).reshape(4, 3))
    m.pose_covariance = np.tile(np.eye(3) * 0.01, (4, 1, 1))
    m.edges = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    m.edge_pose = np.zeros((4, 3))
    m.edge_covariance = np.tile(np.eye(3), (4, 1, 1))
    back = PlaceMap.load(m.save(tmp_path / "slam.npz"))
    np.testing.assert_array_equal(back.edges, m.edges)
    np.testing.assert_array_equal(back.pose_covariance, m.pose_covariance)
    m.edges = np.array([[0, 9]])
    m.edge_pose = m.edge_covariance = None
    with pytest.raises(InputError, match="edges name places"):
        m.validate()


def _write_zip(path, members: dict[str, bytes]):
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)


def _npy(arr) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()


def test_bad_foreign_and_old_map_files_are_errors_naming_the_file(tmp_path):
    ref, _ = _scenes(n=4)
    good = build_map(ref, "dct")
    data = good.to_bytes()
    meta = good.meta()
    cases = {
        "empty.npz": b"",
        "text.npz": b"hello, not a map\n",
        "truncated.npz": data[: len(data) // 2],
    }
    for name, content in cases.items():
        (tmp_path / name).write_bytes(content)
    newer = meta | {"format_version": FORMAT_VERSION + 1}
    foreign = meta | {"format": "someone-else"}
    for name, mt in (("newer.npz", newer), ("foreign.npz", foreign)):
        raw = np.frombuffer(json.dumps(mt).encode(), np.uint8)
        _write_zip(tmp_path / name, {"meta.npy": _npy(raw), "frame_index.npy": _npy(np.arange(4))})
    raw = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    _write_zip(
        tmp_path / "pickle.npz",
        {"meta.npy": _npy(raw), "frame_index.npy": _npy(np.array([{}, 1, 2, 3], dtype=object))},
    )
    _write_zip(
        tmp_path / "missing.npz", {"meta.npy": _npy(raw), "frame_index.npy": _npy(np.arange(4))}
    )
    _write_zip(
        tmp_path / "shape.npz",
        {"meta.npy": _npy(raw), "frame_index.npy": _npy(np.arange(4)),
         "features.npy": _npy(np.zeros((3, 5)))},
    )  # fmt: skip
    expect = {
        "empty.npz": "not a zip",
        "text.npz": "not a zip",
        "truncated.npz": "not a zip|damaged",
        "newer.npz": f"format version {FORMAT_VERSION + 1}",
        "foreign.npz": "format 'someone-else'",
        "pickle.npz": "damaged|dtype object",
        "missing.npz": "missing",
        "shape.npz": "features has shape",
    }
    for name, pattern in expect.items():
        with pytest.raises(DatasetError, match=pattern) as err:
            PlaceMap.load(tmp_path / name)
        assert str(tmp_path / name) in str(err.value)
    good.save(tmp_path / "dct.npz")
    with pytest.raises(DatasetError, match="method 'dct', not 'lham'"):
        PlaceMap.load(tmp_path / "dct.npz", method="lham")
    with pytest.raises(DatasetError, match="a folder"):
        PlaceMap.load(tmp_path)


def test_fuzzed_map_files_load_or_fail_with_a_cinav_error(tmp_path):
    ref, qry = _scenes(n=5)
    data = build_map(ref, "lham", tolerance=0.3).to_bytes()
    rng = np.random.default_rng(17)
    for trial in range(60):
        b = bytearray(data)
        if trial % 3 == 0:
            b = b[: int(rng.integers(0, len(b)))]
        else:
            for _ in range(int(rng.integers(1, 8))):
                b[int(rng.integers(0, len(b)))] = int(rng.integers(0, 256))
        try:
            m = PlaceMap.from_bytes(bytes(b), name=f"fuzz{trial}")
        except CinavError as exc:
            assert f"fuzz{trial}" in str(exc)
            continue
        Localiser(m).step(qry[0])  # what loads must also run


def test_online_vote_filter_equals_the_offline_filter():
    rng = np.random.default_rng(5)
    for trial in range(40):
        r = np.cumsum(rng.integers(-1, 3, 60)) // 3
        jumps = rng.random(60) < 0.2
        r[jumps] = rng.integers(0, 30, int(jumps.sum()))
        window, jump = int(rng.integers(1, 5)), [None, 0, 1, 2, 3][trial % 5]
        f = OnlineVoteFilter(window=window, max_jump=jump)
        assert [f.step(int(v)) for v in r] == vote_filter(r, window=window, max_jump=jump).tolist()


def test_localiser_vote_filter_is_causal_and_skips_none():
    ref, qry = _scenes()
    m = build_map(ref, "lham", tolerance=0.3, luminosity_tolerance=None)
    raw = [s.raw_place for s in localise(m, qry)]
    filt = [s.place for s in localise(m, qry, filter="vote")]
    answered = [r for r in raw if r >= 0]
    expect = iter(vote_filter(np.array(answered)).tolist())
    assert filt == [next(expect) if r >= 0 else r for r in raw]
    # causal: the answer for frame t does not change when later frames follow
    loc = Localiser(m, filter="vote")
    first = [loc.step(q).place for q in qry[:6]]
    assert first == filt[:6]


def test_unsupervised_map_never_stores_two_views_that_recognise_each_other():
    rng = np.random.default_rng(3)
    base = np.kron(rng.uniform(30, 220, (8, 30)), np.ones((8, 8)))
    frames = [np.clip(np.roll(base, i, axis=1) + rng.normal(0, 2, base.shape), 0, 255)
              for i in range(30)]  # fmt: skip
    mem = DualLHAMMemory(tolerance=0.3, luminosity_tolerance=None)
    stored = map_unsupervised(mem, frames)
    assert 1 < len(stored) < len(frames)  # it stores some, not all
    R = mem.recognise_many([frames[int(i)] for i in stored])  # row: view, column: pair
    for i in range(len(stored)):
        for j in range(i + 1, len(stored)):
            assert not R[j, i]  # an earlier pair never recognised a later stored view
            assert not (R[i, j] and R[j, i])


def test_localise_on_a_simulated_travel_equals_the_offline_protocol():
    from cinav.places.protocol_lham import LHAMProtocolConfig, run_lham_protocol
    from cinav.simulate.optical_walk import simulate_travel

    trav = [simulate_travel(1, t, seed=0, max_frames=24) for t in (1, 2)]

    class Walk:  # the two travels as the protocol reads a walk
        def __len__(self):
            return 2

        def __getitem__(self, i):
            t = trav[i]
            frames = [t.frames[j] for j in range(len(t))]

            class Travel(list):
                odometry = t.odometry
                name = f"{i + 1:02d}"

            return Travel(frames)

        def positions(self, i):
            return trav[i].world_poses[:, :2] * 1000.0

    walk = Walk()
    cfg = LHAMProtocolConfig(tolerance=0.6, luminosity_tolerance=None, spacing_mm=300.0)
    offline = run_lham_protocol(walk, cfg)
    m = build_map(walk[0], "lham", odometry=trav[0].odometry, spacing_m=0.3,
                  tolerance=0.6, luminosity_tolerance=None)  # fmt: skip
    np.testing.assert_array_equal(m.frame_index, offline.map_indices)
    steps = localise(m, walk[1])
    stair = [s.place + 1 if s.place >= 0 else {-1: -1, -2: 0}[s.place] for s in steps]
    assert stair == offline.travels[0].staircase.tolist()
    assert any(s.place >= 0 for s in steps)  # not a comparison of two empty answers


def test_build_map_and_localiser_check_their_inputs():
    ref, _ = _scenes(n=4)
    with pytest.raises(CinavError, match="method"):
        build_map(ref, "sift")
    with pytest.raises(CinavError, match="odometry"):
        build_map(ref, "lham", spacing_m=0.6)
    with pytest.raises(CinavError, match="unsupervised"):
        build_map(ref, "hog", unsupervised=True)
    with pytest.raises(CinavError, match="no frames"):
        build_map([], "hog")
    with pytest.raises(CinavError, match="unknown"):
        build_map(ref, "hog", blob=3)
    with pytest.raises(CinavError, match="filter"):
        Localiser(build_map(ref, "hog"), filter="sequence")
