"""Realism check of the simulated walks: neither trivial nor hopeless, and light matters.

The same simple baselines as on the real GardensPoint traversals (where day→day gives about
0.5 and day→night near chance): on a walk of constant light they should recognise most but
not all places; on a walk whose light changes between travels they should do worse, worst
for the travel whose brightness changed most.
"""

from __future__ import annotations

import pytest

from cinav.places.baselines import BASELINES
from cinav.places.realism import check_simulated_walk


@pytest.fixture(scope="module")
def checks():
    return {w: check_simulated_walk(w, travels=3, step=4) for w in (1, 4)}


def test_constant_light_walk_is_neither_trivial_nor_hopeless(checks):
    c = checks[1]
    chance = 1.0 / c.n_places
    for name, _, _ in BASELINES:
        for rate in c.rates[name].values():
            assert 5 * chance < rate < 0.95, (name, c.rates)


def test_recognition_falls_with_lighting_change(checks):
    const, changing = checks[1], checks[4]
    assert max(changing.brightness_change.values()) > 5 * max(const.brightness_change.values())
    for name, _, _ in BASELINES:
        assert changing.mean_rate(name) < const.mean_rate(name) - 0.1, name
        # the query travel with the largest change of brightness is the worst one
        rates = {**const.rates[name], **{f"w4-{k}": v for k, v in changing.rates[name].items()}}
        bright = {
            **const.brightness_change,
            **{f"w4-{k}": v for k, v in changing.brightness_change.items()},
        }
        worst = min(rates, key=rates.get)
        assert worst == max(bright, key=bright.get), (rates, bright)
