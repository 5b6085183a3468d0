"""Every hose config is a frozen, checked :class:`cinav.config.Config` that round-trips."""

from __future__ import annotations

import dataclasses

import pytest

from cinav.config import Config, load_config, save_config
from cinav.errors import ConfigError
from cinav.hose.camera import OverheadCamera, RenderParams
from cinav.hose.control import ControlParams
from cinav.hose.loop import EpisodeConfig
from cinav.hose.mujoco_backend import MujocoLighting
from cinav.hose.perception import PerceptionParams
from cinav.hose.physics import PhysicsParams
from cinav.hose.state import HoseGeometry
from cinav.hose.task import StartLimits, TaskParams

#: Each config with a few fields away from their defaults.
CHANGED = [
    EpisodeConfig(
        loss=0.2,
        control=ControlParams(shrunk_min=0.35, leader_speed="fast"),
        hand_waypoints=((2.0, 0.3), (5.0, -0.1)),
        physics_params=PhysicsParams(hose_bending_stiffness=5e-4, robot_hose_contact=False),
        perception_params=PerceptionParams(fork_length=0.0),
        start_limits=(("leader_x", (0.0, 0.1)), ("max_tries", 50)),
        radio_copies=2,
    ),
    ControlParams(stretched_max=0.1, unseen="stop", refresh_frames=0),
    PhysicsParams(dt=0.004, large_angle_bending=False, projection_max_iter=4),
    PerceptionParams(roi_margin=1.5, min_blue_contrast=10.0),
    RenderParams(floor_rgb=(190, 180, 150), lamp_xyz=(0.0, 1.0, 3.0), noise_seed=3),
    TaskParams(goal_x=1.5),
    StartLimits(leader_x=(0.1, 0.2), max_tries=10),
    HoseGeometry(n_nodes=21),
    OverheadCamera(tilt_deg=55.0, target_xy=(0.5, 0.1)),
    MujocoLighting(ambient=0.3),
]


@pytest.mark.parametrize("config", CHANGED, ids=lambda c: type(c).__name__)
def test_frozen_and_dict_round_trip(config):
    cls = type(config)
    assert isinstance(config, Config) and cls.__dataclass_params__.frozen
    assert cls.from_dict(config.to_dict()) == config
    assert cls.from_dict(cls().to_dict()) == cls()
    assert config != cls()  # the case above is not the default one
    field = dataclasses.fields(config)[0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(config, field.name, getattr(config, field.name))


@pytest.mark.parametrize("config", CHANGED, ids=lambda c: type(c).__name__)
def test_every_field_has_an_attributes_line(config):
    doc = type(config).__doc__
    section = doc.split("Attributes\n    ----------\n")[1]
    for f in dataclasses.fields(config):
        assert any(
            line.startswith("    ") and not line.startswith("     ")
            and f.name in [n.strip() for n in line.split(" : ")[0].split(",")]
            for line in section.splitlines()
        ), f.name  # fmt: skip


def test_nested_change_survives_a_yaml_file(tmp_path):
    cfg = dataclasses.replace(
        EpisodeConfig(), control=ControlParams(shrunk_min=0.4, speed_fast=0.1)
    )
    path = save_config(tmp_path / "episode.yaml", cfg)
    back = load_config(path, EpisodeConfig)
    assert back == cfg and back.control.shrunk_min == 0.4 and back.control.speed_fast == 0.1
    # a partial file takes the defaults for the rest
    (tmp_path / "partial.yaml").write_text("physics_params:\n  hose_bending_stiffness: 0.0005\n")
    part = load_config(tmp_path / "partial.yaml", EpisodeConfig)
    assert part.physics_params == PhysicsParams(hose_bending_stiffness=5e-4)
    assert part.resolved_physics.dt == part.dt


@pytest.mark.parametrize(
    "cls, data, match",
    [
        (EpisodeConfig, {"control": {"shrunk_min": 0.1}}, "shrunk_min"),
        (EpisodeConfig, {"start_limits": [["leader_z", [0, 1]]]}, "leader_z"),
        (EpisodeConfig, {"start_limits": [["leader_x", [0.3, 0.1]]]}, "leader_x"),
        (EpisodeConfig, {"radio_copies": 0}, "radio_copies"),
        (EpisodeConfig, {"record_frames": "yes"}, "record_frames"),
        (RenderParams, {"hose_rgb": [32, 32, 300]}, "hose_rgb"),
        (StartLimits, {"max_tries": 0}, "max_tries"),
        (HoseGeometry, {"n_nodes": 40}, "n_nodes"),
        (HoseGeometry, {"robot_width_m": 0.0}, "robot_width_m"),
    ],
)
def test_bad_values_are_named(cls, data, match):
    with pytest.raises(ConfigError, match=match):
        cls.from_dict(data)
